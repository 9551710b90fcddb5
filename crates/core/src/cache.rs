//! The track Green's-function cache: one [`TrackGreen`] per distinct track configuration, shared
//! read-only across threads, and per speed on it a [`SpeedPlan`]: the sampled moving-contact
//! Green's function and the fast method's fitted convolution. On discrete sleepers the track's part
//! also holds the sleepers' force kernels ([`SleeperKernels`], per Δt and horizon too), which every
//! speed and offset on that track shares.
//!
//! It lives in the core, beside the engine, so that any program (a binding, a driver) that solves
//! many runs shares their plans without the sweep's Parquet, plots or threads. It is thread-safe
//! and spawns nothing: each entry is built once even when many threads ask for it at the same
//! moment (a `OnceLock` per key), by the thread that asked first.
//!
//! The keys are the whole key types, never a list of their fields kept by hand: a [`TrackKey`]
//! (the track and the frequency grid), a [`PlanKey`] with the solver (whose track loads a plan
//! holds), and a [`SleepersKey`]. Each is turned into its `Debug` text ([`Key`]): Rust writes an
//! `f64` there as the shortest text that reads back to the same bits, so two keys share an entry
//! exactly when every field has the same bits (validated values are never NaN), and a field added
//! to any of those types (or to the [`Track`] inside them) is in the key without a line changed
//! here.

use crate::problem::{Method, Problem};
use crate::solver::track_discrete::{self, at_offset_zero, SleeperKernels};
use crate::solver::{LoadSet, PlanKey, SpeedPlan};
use crate::track::{Quadrature, Track, TrackGreen};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// The most speed plans kept (about 50 kB each at the default settings).
pub const MAX_MOVING_ENTRIES: usize = 2048;

/// What a track's Green's data depends on: the track (with its sleepers' offset) and the frequency
/// grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackKey {
    /// The track.
    pub track: Track,
    /// The upper limit of the inverse Fourier integral (Hz).
    pub green_max_frequency_hz: f64,
    /// Its frequency step (Hz).
    pub green_frequency_step_hz: f64,
}

/// What a discrete track's sleeper kernels depend on: the track at offset 0, the grid, Δt and the
/// horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct SleepersKey {
    /// The track's part, its sleepers at offset 0.
    pub track: TrackKey,
    /// Δt (s).
    pub time_step_s: f64,
    /// T (s).
    pub green_horizon_s: f64,
    /// The time quadrature they are tabulated for (the plan key's: a bogie's keep the product rule).
    pub time_quadrature: Quadrature,
}

/// A key as the cache's maps hold it: the `Debug` text of a whole key value (see the module's
/// doc), hashable and exact to the bit.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Key(String);

impl Key {
    /// The key of any key value: every field of it, to the bit.
    pub fn of(key: &impl std::fmt::Debug) -> Key {
        Key(format!("{key:?}"))
    }
}

/// The key of this problem's track and frequency grid.
pub fn track_key(problem: &Problem, method: &Method) -> TrackKey {
    TrackKey {
        track: problem.track,
        green_max_frequency_hz: method.green_max_frequency_hz,
        green_frequency_step_hz: method.green_frequency_step_hz,
    }
}

/// The cache key of this problem's speed plan: its [`PlanKey`] (a speed's part on sleepers does
/// not depend on their offset: it is tabulated across a bay) and the solver, whose track loads the
/// plan holds.
pub fn plan_key(problem: &Problem, method: &Method) -> Key {
    Key::of(&(PlanKey::for_run(problem, method), method.solver))
}

/// The key of this problem's sleeper kernels (any offset).
pub fn sleepers_key(problem: &Problem, method: &Method) -> SleepersKey {
    let track = TrackKey { track: at_offset_zero(&problem.track), ..track_key(problem, method) };
    let time_quadrature = PlanKey::for_run(problem, method).time_quadrature();
    SleepersKey { track, time_step_s: method.time_step_s, green_horizon_s: method.green_horizon_s, time_quadrature }
}

/// A thread-safe cache of track plans and of their moving-contact Green's functions, the plans
/// made with the kernels of one [`LoadSet`] (every load unless [`GreenCache::for_loads`] says).
#[derive(Default)]
pub struct GreenCache {
    loads: LoadSet,
    tracks: Mutex<HashMap<Key, Arc<OnceLock<Arc<TrackGreen>>>>>,
    moving: Mutex<HashMap<Key, Arc<OnceLock<Arc<SpeedPlan>>>>>,
    sleepers: Mutex<HashMap<Key, Arc<OnceLock<Arc<SleeperKernels>>>>>,
    track_builds: AtomicUsize,
    sleeper_builds: AtomicUsize,
}

impl GreenCache {
    /// An empty cache; its plans have every load's kernels.
    pub fn new() -> GreenCache {
        GreenCache::default()
    }

    /// An empty cache whose plans have the kernels of `loads` only
    /// ([`SpeedPlan::from_parts_for`]): what a sweep that needs only some summary fields keeps.
    pub fn for_loads(loads: LoadSet) -> GreenCache {
        GreenCache { loads, ..GreenCache::default() }
    }

    /// The loads its plans are made for.
    pub fn loads(&self) -> LoadSet {
        self.loads
    }

    /// The plan for this problem's track on this method's frequency grid, built on first use.
    pub fn track(&self, problem: &Problem, method: &Method) -> Arc<TrackGreen> {
        let key = Key::of(&track_key(problem, method));
        let cell = self.tracks.lock().expect("cache lock").entry(key).or_default().clone();
        cell.get_or_init(|| {
            self.track_builds.fetch_add(1, Ordering::Relaxed);
            Arc::new(TrackGreen::new(&problem.track, method.green_max_frequency_hz, method.green_frequency_step_hz))
        })
        .clone()
    }

    /// The plan for this problem's speed, time step and horizon on its track.
    pub fn plan(&self, problem: &Problem, method: &Method) -> Arc<SpeedPlan> {
        let key = plan_key(problem, method);
        let cell = {
            let mut map = self.moving.lock().expect("cache lock");
            if map.len() >= MAX_MOVING_ENTRIES && !map.contains_key(&key) {
                None
            } else {
                Some(map.entry(key).or_default().clone())
            }
        };
        let build = || {
            let track = self.track(problem, method);
            let sleepers = self.sleepers(problem, method);
            Arc::new(
                SpeedPlan::from_parts_for(&track, sleepers, problem, method, self.loads)
                    .expect("the cache keys the track, the grid, the time step and the horizon"),
            )
        };
        match cell {
            Some(cell) => cell.get_or_init(build).clone(),
            None => build(),
        }
    }

    /// On discrete sleepers, their force kernels for this problem's track (at any offset), Δt and
    /// horizon, built on first use; `None` on the continuous foundation.
    pub fn sleepers(&self, problem: &Problem, method: &Method) -> Option<Arc<SleeperKernels>> {
        track_discrete::sleepers(&problem.track)?;
        let key = sleepers_key(problem, method);
        let cell = self.sleepers.lock().expect("cache lock").entry(Key::of(&key)).or_default().clone();
        let kernels = cell.get_or_init(|| {
            self.sleeper_builds.fetch_add(1, Ordering::Relaxed);
            Arc::new(
                SleeperKernels::for_run_with(&key.track.track, method, key.time_quadrature)
                    .expect("a validated case's discrete track tabulates its sleeper kernels"),
            )
        });
        Some(kernels.clone())
    }

    /// The first of `points` with each plan key, at most `cap` of them: the plans worth building
    /// ahead, in parallel, with [`GreenCache::prepare_plan`] (otherwise threads that reach the same
    /// speed at the same moment wait on one another's plan, and building them becomes serial).
    pub fn distinct_plans(points: impl Iterator<Item = (Problem, Method)>, cap: usize) -> Vec<(Problem, Method)> {
        let mut seen = std::collections::HashSet::new();
        points.filter(|(p, m)| seen.insert(plan_key(p, m))).take(cap).collect()
    }

    /// Builds this point's plan and does its per-speed work ([`SpeedPlan::prepare`]) now.
    pub fn prepare_plan(&self, problem: &Problem, method: &Method) {
        self.plan(problem, method).prepare(method);
    }

    /// How many discrete tracks' sleeper kernels were tabulated.
    pub fn sleeper_builds(&self) -> usize {
        self.sleeper_builds.load(Ordering::Relaxed)
    }

    /// How many track plans were computed.
    pub fn track_builds(&self) -> usize {
        self.track_builds.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Case;

    fn resolved(json: &str) -> (Problem, Method) {
        Case::from_json_str(json).unwrap().resolve().unwrap()
    }

    /// A track configuration includes the support and the spacing; the speed's part on sleepers
    /// does not depend on the offset, so offsets share it, while the track part keys the offset.
    #[test]
    fn the_keys_hold_the_support_and_the_spacing_and_the_offset_only_for_the_track() {
        let (continuous, m) = resolved("{}");
        let (a, _) = resolved(r#"{"support": "discrete", "sleeper_offset_m": 0.1}"#);
        let (b, _) = resolved(r#"{"support": "discrete", "sleeper_offset_m": 0.4}"#);
        let (c, _) = resolved(r#"{"support": "discrete", "sleeper_spacing_m": 0.65, "sleeper_offset_m": 0.1}"#);
        assert_ne!(plan_key(&continuous, &m), plan_key(&a, &m));
        assert_eq!(plan_key(&a, &m), plan_key(&b, &m));
        assert_ne!(plan_key(&a, &m), plan_key(&c, &m));
        assert_ne!(Key::of(&track_key(&a, &m)), Key::of(&track_key(&b, &m)));
        // The continuous track's key ignores the sleeper parameters it does not use, and the Euler
        // rail's the Timoshenko ones.
        let (d, _) = resolved(r#"{"sleeper_spacing_m": 0.7, "rail_shear_modulus_pa": 8e10}"#);
        assert_eq!(plan_key(&continuous, &m), plan_key(&d, &m));
        // Every part of the run's plan key is in the cache's: speed, Δt, horizon, grid, solver.
        for other in [
            r#"{"speed_m_s": 15.000000000000002}"#,
            r#"{"time_step_s": 3.9999999999999996e-5}"#,
            r#"{"green_horizon_s": 0.07}"#,
            r#"{"green_max_frequency_hz": 8000}"#,
            r#"{"green_frequency_step_hz": 5}"#,
            r#"{"solver_method": "literal"}"#,
            r#"{"rail_model": "timoshenko"}"#,
            r#"{"pad_damping_n_s_m2": 9.1e4}"#,
        ] {
            let (p, m2) = resolved(other);
            assert_ne!(plan_key(&continuous, &m), plan_key(&p, &m2), "{other}");
        }
    }

    /// The sleepers' force kernels are the track's part: two speeds and two offsets on one
    /// discrete track tabulate them once, and the plans share them; another time step is another.
    #[test]
    fn the_sleeper_kernels_are_built_once_per_track_time_step_and_horizon() {
        let cache = GreenCache::new();
        let short = r#""support": "discrete""#;
        let runs = [
            format!(r#"{{"speed_m_s": 20, {short}}}"#),
            format!(r#"{{"speed_m_s": 30, "sleeper_offset_m": 0.2, {short}}}"#),
        ];
        let plans: Vec<_> = runs.iter().map(|j| resolved(j)).map(|(p, m)| cache.plan(&p, &m)).collect();
        assert_eq!(cache.sleeper_builds(), 1);
        let shared = |k: usize| Arc::as_ptr(&plans[k].discrete().unwrap().sleepers);
        assert_eq!(shared(0), shared(1));
        let (p, m) = resolved(&format!(r#"{{"speed_m_s": 20, "time_step_s": 5e-5, {short}}}"#));
        cache.plan(&p, &m);
        assert_eq!(cache.sleeper_builds(), 2);
        // The continuous track has none.
        let (p, m) = resolved("{}");
        assert!(cache.sleepers(&p, &m).is_none());
    }
}
