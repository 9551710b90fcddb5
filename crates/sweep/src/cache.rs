//! The track Green's-function cache: one [`TrackGreen`] per distinct track configuration, shared
//! read-only across threads, and per speed on it a [`SpeedPlan`]: the sampled moving-contact
//! Green's function and the fast method's fitted convolution. On discrete sleepers the track's part
//! also holds the sleepers' force kernels ([`SleeperKernels`], per Δt and horizon too), which every
//! speed and offset on that track shares.
//!
//! The key is the bit pattern of every track parameter and of the frequency grid, so two
//! configurations share an entry exactly when they would compute the same data. Each entry is
//! built once even when many threads ask for it at the same moment (a `OnceLock` per key).

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use wheelflat_core::solver::track_discrete::{self, at_offset_zero, SleeperKernels};
use wheelflat_core::{
    Method, Problem, Rail, Sleepers, SolverMethod, SpeedPlan, Support, Timoshenko, Track, TrackGreen,
};

/// The most speed plans kept (about 50 kB each at the default settings).
pub const MAX_MOVING_ENTRIES: usize = 2048;

type TrackKey = [u64; 17];
/// What a speed plan depends on: the track, the frequency grid, the speed, Δt, the horizon and the
/// solver (whose track loads a plan holds).
pub type MovingKey = (TrackKey, [u64; 4]);

/// What a discrete track's sleeper kernels depend on: the track at offset 0, the grid, Δt and the
/// horizon.
type SleepersKey = (TrackKey, [u64; 2]);

/// The cache key of this problem's speed plan.
pub fn plan_key(problem: &Problem, method: &Method) -> MovingKey {
    (
        // A speed's part on sleepers does not depend on their offset (it is tabulated across a bay).
        track_key(&at_offset_zero(&problem.track), method),
        [
            problem.speed_m_s.to_bits(),
            method.time_step_s.to_bits(),
            method.green_horizon_s.to_bits(),
            match method.solver {
                SolverMethod::Fast => 0,
                SolverMethod::Literal => 1,
            },
        ],
    )
}

/// The key of a track's Green's data: every parameter of the track, by exhaustive destructuring
/// (a new field of [`Track`] does not compile until it is keyed here), and the frequency grid.
fn track_key(track: &Track, method: &Method) -> TrackKey {
    let Track {
        rail_youngs_modulus_pa,
        rail_second_moment_m4,
        rail_mass_kg_m,
        pad_stiffness_n_m2,
        pad_damping_n_s_m2,
        sleeper_mass_kg_m,
        ballast_stiffness_n_m2,
        ballast_damping_n_s_m2,
        rail,
        support,
    } = *track;
    // The support as a tag and its sleepers (NaN on the continuous foundation).
    let (support, spacing, offset) = match support {
        Support::Continuous => (0.0, f64::NAN, f64::NAN),
        Support::Discrete(Sleepers { sleeper_spacing_m, sleeper_offset_m }) => {
            (1.0, sleeper_spacing_m, sleeper_offset_m)
        }
    };
    // The rail model as a tag and its data (NaN for the Euler rail, which has none: Euler tracks that
    // differ only in the unused Timoshenko parameters share one entry).
    let (tag, shear, kappa, density) = match rail {
        Rail::Euler => (0.0, f64::NAN, f64::NAN, f64::NAN),
        Rail::Timoshenko(Timoshenko { rail_shear_modulus_pa, rail_shear_coefficient, rail_density_kg_m3 }) => {
            (1.0, rail_shear_modulus_pa, rail_shear_coefficient, rail_density_kg_m3)
        }
    };
    [
        rail_youngs_modulus_pa,
        rail_second_moment_m4,
        rail_mass_kg_m,
        pad_stiffness_n_m2,
        pad_damping_n_s_m2,
        sleeper_mass_kg_m,
        ballast_stiffness_n_m2,
        ballast_damping_n_s_m2,
        method.green_max_frequency_hz,
        method.green_frequency_step_hz,
        tag,
        shear,
        kappa,
        density,
        support,
        spacing,
        offset,
    ]
    .map(f64::to_bits)
}

/// A thread-safe cache of track plans and of their moving-contact Green's functions.
#[derive(Default)]
pub struct GreenCache {
    tracks: Mutex<HashMap<TrackKey, Arc<OnceLock<Arc<TrackGreen>>>>>,
    moving: Mutex<HashMap<MovingKey, Arc<OnceLock<Arc<SpeedPlan>>>>>,
    sleepers: Mutex<HashMap<SleepersKey, Arc<OnceLock<Arc<SleeperKernels>>>>>,
    track_builds: AtomicUsize,
    sleeper_builds: AtomicUsize,
}

impl GreenCache {
    /// An empty cache.
    pub fn new() -> GreenCache {
        GreenCache::default()
    }

    /// The plan for this problem's track on this method's frequency grid, built on first use.
    pub fn track(&self, problem: &Problem, method: &Method) -> Arc<TrackGreen> {
        let key = track_key(&problem.track, method);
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
                SpeedPlan::from_parts(&track, sleepers, problem, method)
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
    fn sleepers(&self, problem: &Problem, method: &Method) -> Option<Arc<SleeperKernels>> {
        track_discrete::sleepers(&problem.track)?;
        let track = at_offset_zero(&problem.track);
        let key = (track_key(&track, method), [method.time_step_s.to_bits(), method.green_horizon_s.to_bits()]);
        let cell = self.sleepers.lock().expect("cache lock").entry(key).or_default().clone();
        let kernels = cell.get_or_init(|| {
            self.sleeper_builds.fetch_add(1, Ordering::Relaxed);
            Arc::new(
                SleeperKernels::for_run(&track, method)
                    .expect("a validated case's discrete track tabulates its sleeper kernels"),
            )
        });
        Some(kernels.clone())
    }

    /// Builds, in parallel, the plan of the first of `points` with each plan key, at most `cap`
    /// plans, and does each one's per-speed work ([`SpeedPlan::prepare`]): otherwise threads that
    /// reach the same speed at the same moment wait on one another's plan, and building them
    /// becomes serial. The plans past `cap` are built on demand.
    pub fn prepare(&self, points: impl Iterator<Item = (Problem, Method)>, cap: usize) {
        use rayon::prelude::*;
        let mut seen = std::collections::HashSet::new();
        let firsts: Vec<_> = points.filter(|(p, m)| seen.insert(plan_key(p, m))).take(cap).collect();
        firsts.par_iter().for_each(|(problem, method)| {
            self.plan(problem, method).prepare(method);
        });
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
    use wheelflat_core::Case;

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
        assert_ne!(track_key(&a.track, &m), track_key(&b.track, &m));
        // The continuous track's key ignores the sleeper parameters it does not use.
        let (d, _) = resolved(r#"{"sleeper_spacing_m": 0.7}"#);
        assert_eq!(plan_key(&continuous, &m), plan_key(&d, &m));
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
