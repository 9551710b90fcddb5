//! [`SpeedPlan`]: everything a run needs that depends on the track and the speed (with Δt and the
//! horizon) but not on the vehicle, the flat or the load, with the key it was made for
//! ([`PlanKey`]), checked on every use.

use super::loads::{FastLoads, LoadKernels, LoadSet};
use super::model::{ContactKernel, TrackModel};
use super::record::Record;
use super::time_loop::Run;
use super::uniform::Uniform;
use super::{track_discrete, track_fast};
use crate::error::{Error, Result, Shown};
use crate::problem::{Method, Problem, SolverMethod};
use crate::track::{MovingGreen, Quadrature, Response, Track, TrackGreen};

/// Refuses Green's data made for another track or frequency grid than the run's: it would give
/// another track's response without any sign of it.
fn check_green(green: &TrackGreen, problem: &Problem, method: &Method) -> Result<()> {
    if green.track() != &problem.track {
        return Err(Error::invalid(
            "track",
            format!("{:?}", problem.track),
            format!("the Green's data given is for another track, {:?}", green.track()),
        ));
    }
    let grid = (method.green_max_frequency_hz, method.green_frequency_step_hz);
    if green.frequency_grid() != grid {
        return Err(Error::invalid(
            "green_max_frequency_hz, green_frequency_step_hz",
            grid_shown(grid),
            format!("the Green's data given is for another frequency grid, {}", grid_shown(green.frequency_grid())),
        ));
    }
    Ok(())
}

/// A frequency grid (f_max, df) as a message shows it.
fn grid_shown((f_max, df): (f64, f64)) -> String {
    format!("({}, {}) Hz", f_max.shown(), df.shown())
}

/// What a [`SpeedPlan`] was made for: its kernels hold for this speed, Δt and horizon, on this
/// track and frequency grid, and for nothing else. On discrete sleepers the track is keyed with
/// its sleepers at offset 0: the kernels are tabulated across a bay, so one plan serves every
/// offset.
///
/// [`solve_planned`](crate::solve_planned) and [`solve_summary`](crate::solve_summary) check it
/// against the run ([`PlanKey::check`]) and refuse a plan made for another one with
/// [`Error::PlanMismatch`]. The sweep's cache keys its plans by it ([`crate::cache`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanKey {
    pub(crate) speed_m_s: f64,
    pub(crate) time_step_s: f64,
    pub(crate) green_horizon_s: f64,
    pub(crate) green_max_frequency_hz: f64,
    pub(crate) green_frequency_step_hz: f64,
    pub(crate) time_quadrature: Quadrature,
    pub(crate) track: Track,
    /// A bogie's axle spacing (its cross kernels depend on it); `None` for one wheel.
    pub(crate) axle_spacing_m: Option<f64>,
}

impl PlanKey {
    /// The key of this run's plan: its speed, Δt, horizon, frequency grid and track (sleepers at
    /// offset 0).
    pub fn for_run(problem: &Problem, method: &Method) -> PlanKey {
        PlanKey {
            speed_m_s: problem.speed_m_s,
            time_step_s: method.time_step_s,
            green_horizon_s: method.green_horizon_s,
            green_max_frequency_hz: method.green_max_frequency_hz,
            green_frequency_step_hz: method.green_frequency_step_hz,
            // Every vehicle on every track model: on sleepers the kernels over a bay (a bogie's
            // cross kernels too) and the sleepers' are tabulated for it.
            time_quadrature: method.time_quadrature,
            track: track_discrete::at_offset_zero(&problem.track),
            axle_spacing_m: problem.bogie.map(|b| b.bogie.axle_spacing_m),
        }
    }

    /// V (m/s).
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }
    /// Δt (s).
    pub fn time_step_s(&self) -> f64 {
        self.time_step_s
    }
    /// T, the Green's functions' horizon (s).
    pub fn green_horizon_s(&self) -> f64 {
        self.green_horizon_s
    }
    /// The upper limit of the inverse Fourier integral (Hz).
    pub fn green_max_frequency_hz(&self) -> f64 {
        self.green_max_frequency_hz
    }
    /// Its frequency step (Hz).
    pub fn green_frequency_step_hz(&self) -> f64 {
        self.green_frequency_step_hz
    }
    /// How its kernels' taps are computed.
    pub fn time_quadrature(&self) -> Quadrature {
        self.time_quadrature
    }
    /// The track, its sleepers (if any) at offset 0.
    pub fn track(&self) -> &Track {
        &self.track
    }
    /// A bogie's axle spacing (m), for a bogie's plan.
    pub fn axle_spacing_m(&self) -> Option<f64> {
        self.axle_spacing_m
    }

    /// Refuses a run that this key's plan was not made for: [`Error::PlanMismatch`] names the
    /// first part that differs (`speed_m_s`, `time_step_s`, `green_horizon_s`,
    /// `green_max_frequency_hz`, `green_frequency_step_hz` or `track`) with both values.
    pub fn check(&self, problem: &Problem, method: &Method) -> Result<()> {
        let run = PlanKey::for_run(problem, method);
        let numbers = [
            ("speed_m_s", self.speed_m_s, run.speed_m_s),
            ("time_step_s", self.time_step_s, run.time_step_s),
            ("green_horizon_s", self.green_horizon_s, run.green_horizon_s),
            ("green_max_frequency_hz", self.green_max_frequency_hz, run.green_max_frequency_hz),
            ("green_frequency_step_hz", self.green_frequency_step_hz, run.green_frequency_step_hz),
        ];
        for (field, plan, run) in numbers {
            if plan.to_bits() != run.to_bits() {
                return Err(Error::PlanMismatch { field: field.to_string(), plan: plan.shown(), run: run.shown() });
            }
        }
        if self.time_quadrature != run.time_quadrature {
            return Err(Error::PlanMismatch {
                field: "time_quadrature".to_string(),
                plan: self.time_quadrature.name().to_string(),
                run: run.time_quadrature.name().to_string(),
            });
        }
        if self.track != run.track {
            return Err(Error::PlanMismatch {
                field: "track".to_string(),
                plan: format!("{:?}", self.track),
                run: format!("{:?}", run.track),
            });
        }
        if self.axle_spacing_m.map(f64::to_bits) != run.axle_spacing_m.map(f64::to_bits) {
            let shown = |a: Option<f64>| a.map_or("none (one wheel)".to_string(), |a| a.shown());
            return Err(Error::PlanMismatch {
                field: "axle_spacing_m".to_string(),
                plan: shown(self.axle_spacing_m),
                run: shown(run.axle_spacing_m),
            });
        }
        Ok(())
    }
}

/// Everything a run needs that depends on the track and the speed (with Δt and the horizon) but
/// not on the vehicle, the flat or the load: the sampled moving-contact Green's function and, made
/// on first use by the fast method, its fitted recursive convolution. A sweep keeps one per speed
/// and shares it across threads; every run starts from a fresh copy of the convolution at rest.
///
/// A plan carries the key it was made for ([`PlanKey`]), and a run with another speed, Δt,
/// horizon, frequency grid or track is refused ([`Error::PlanMismatch`]): on sleepers especially,
/// the kernels are for the plan's speed while the forces' placement follows the run's.
///
/// With the track loads' kernels too ([`SpeedPlan::from_green`]), the run reports the loads: for
/// the literal method the full kernels, for the fast one their taps (of the kernels with the
/// banded tail of [`LoadKernels::fast`]), of every load or of a [`LoadSet`]
/// ([`SpeedPlan::from_parts_for`]; the loads left out are NaN in every run of the plan).
#[derive(Debug)]
pub struct SpeedPlan {
    key: PlanKey,
    /// The kernel at the contact (on sleepers, above a sleeper) and its fast fit.
    kernel: ContactKernel,
    /// The track model's own part.
    model: ModelPlan,
}

/// Each track model's part of a [`SpeedPlan`]: one arm per model, each a
/// [`TrackModel`](super::model::TrackModel).
#[derive(Debug)]
enum ModelPlan {
    /// A uniform track (the continuous foundation, either rail): the loads' kernels, if any.
    Uniform(Uniform),
    /// Discrete sleepers: the kernels over a bay.
    Sleepers(track_discrete::DiscretePlan),
    /// A bogie on discrete sleepers: the kernels over a bay, and the bogie's (the cross kernels,
    /// the sleepers both wheels reach).
    BogieSleepers(track_discrete::DiscretePlan, Box<track_discrete::BogieBay>),
}

impl SpeedPlan {
    /// A plan for this run around a moving-contact Green's function sampled for it (its speed,
    /// Δt and horizon, on its track and frequency grid, as [`TrackGreen::moving`] gives it),
    /// without the track loads (their outputs are NaN); its fast convolution is fitted with
    /// [`track_fast::FitSettings::for_track`]. Refused when `moving` is sampled at another Δt or
    /// over another horizon, and on discrete sleepers (whose kernels vary over a bay: use
    /// [`SpeedPlan::from_green`]). A `MovingGreen` does not record its speed: that it was sampled
    /// at the problem's speed is the caller's word.
    pub fn for_run(problem: &Problem, method: &Method, moving: MovingGreen) -> Result<SpeedPlan> {
        let settings = track_fast::FitSettings::for_track(&problem.track);
        SpeedPlan::with_settings(problem, method, moving, settings)
    }

    /// As [`SpeedPlan::for_run`], the fast convolution fitted with these settings.
    pub fn with_settings(
        problem: &Problem,
        method: &Method,
        moving: MovingGreen,
        settings: track_fast::FitSettings,
    ) -> Result<SpeedPlan> {
        let key = PlanKey::for_run(problem, method);
        if track_discrete::sleepers(&problem.track).is_some() {
            return Err(Error::PlanMismatch {
                field: "support".to_string(),
                plan: "\"continuous\" (one moving-contact Green's function)".to_string(),
                run: "\"discrete\"".to_string(),
            });
        }
        if moving.dt_s.to_bits() != key.time_step_s.to_bits() {
            return Err(Error::PlanMismatch {
                field: "time_step_s".to_string(),
                plan: moving.dt_s.shown(),
                run: key.time_step_s.shown(),
            });
        }
        let lags = crate::track::lags(key.time_step_s, key.green_horizon_s);
        if moving.samples.len() != lags + 1 {
            return Err(Error::PlanMismatch {
                field: "green_horizon_s".to_string(),
                plan: (moving.dt_s * (moving.samples.len() as f64 - 1.0)).shown(),
                run: key.green_horizon_s.shown(),
            });
        }
        if problem.bogie.is_some() {
            return Err(Error::PlanMismatch {
                field: "vehicle_model".to_string(),
                plan: "one wheel (one moving-contact Green's function)".to_string(),
                run: "\"bogie\" (its cross kernels need the track's Green's data: use SpeedPlan::from_green)"
                    .to_string(),
            });
        }
        Ok(SpeedPlan::keyed(key, moving, settings, ModelPlan::Uniform(Uniform::default())))
    }

    fn keyed(key: PlanKey, moving: MovingGreen, settings: track_fast::FitSettings, model: ModelPlan) -> SpeedPlan {
        SpeedPlan { key, kernel: ContactKernel::new(moving, settings), model }
    }

    /// The plan for this problem's speed, time step and horizon on a track's Green's data, with the
    /// track loads for `method`'s solver (a plan serves one solver); refused when `green` is for
    /// another track or frequency grid.
    pub fn from_green(green: &TrackGreen, problem: &Problem, method: &Method) -> Result<SpeedPlan> {
        SpeedPlan::from_parts(green, None, problem, method)
    }

    /// As [`SpeedPlan::from_green`], and on discrete sleepers around their force kernels when given
    /// (the track's part, shared by every speed: [`track_discrete::SleeperKernels`]; tabulated here
    /// when not); refused when either is for another track, grid, Δt or horizon.
    pub fn from_parts(
        green: &TrackGreen,
        sleepers: Option<std::sync::Arc<track_discrete::SleeperKernels>>,
        problem: &Problem,
        method: &Method,
    ) -> Result<SpeedPlan> {
        SpeedPlan::from_parts_for(green, sleepers, problem, method, LoadSet::ALL)
    }

    /// As [`SpeedPlan::from_parts`], with the kernels of the loads in `loads` only: on a uniform
    /// track by the fast method, the others are not made (about 0.18 ms a load at the defaults) and
    /// every run of the plan reports them as NaN; [`LoadSet::NONE`] makes the plan of
    /// [`SpeedPlan::for_run`]. The literal method's plan and one on discrete sleepers keep every
    /// kernel (a run computes only the loads asked of it: [`crate::solve_summary_for`]).
    pub fn from_parts_for(
        green: &TrackGreen,
        sleepers: Option<std::sync::Arc<track_discrete::SleeperKernels>>,
        problem: &Problem,
        method: &Method,
        loads: LoadSet,
    ) -> Result<SpeedPlan> {
        check_green(green, problem, method)?;
        let (v, dt, horizon) = (problem.speed_m_s, method.time_step_s, method.green_horizon_s);
        if track_discrete::sleepers(&problem.track).is_some() {
            let (f_max, df) = (method.green_max_frequency_hz, method.green_frequency_step_hz);
            let q = PlanKey::for_run(problem, method).time_quadrature;
            let sleepers = match sleepers {
                Some(s) => s,
                None => std::sync::Arc::new(track_discrete::SleeperKernels::for_run_with(&problem.track, method, q)?),
            };
            if !sleepers.is_for(dt, horizon) {
                return Err(Error::invalid(
                    "time_step_s, green_horizon_s",
                    format!("{}, {}", dt.shown(), horizon.shown()),
                    "the sleeper kernels given are for another time step or horizon",
                ));
            }
            let discrete =
                track_discrete::DiscretePlan::with_sleepers_for(q, &problem.track, v, (f_max, df), sleepers)?;
            if let Some(b) = problem.bogie {
                let a = b.bogie.axle_spacing_m;
                let bay = track_discrete::BogieBay::new(&problem.track, &discrete, horizon, (f_max, df), a)?;
                let mut plan = SpeedPlan::on_sleepers(discrete);
                plan.key.axle_spacing_m = Some(a);
                let ModelPlan::Sleepers(discrete) = plan.model else { unreachable!("a plan on sleepers") };
                plan.model = ModelPlan::BogieSleepers(discrete, Box::new(bay));
                return Ok(plan);
            }
            return Ok(SpeedPlan::on_sleepers(discrete));
        }
        let settings = track_fast::FitSettings::for_track(&problem.track);
        let key = PlanKey::for_run(problem, method);
        let q = key.time_quadrature;
        // One wheel by the corrected taps: the terms' steps of the contact's kernel, shared with
        // the fast loads' heads (the same bits, made once).
        let shared = (q == Quadrature::Corrected && problem.bogie.is_none()).then(|| green.speed_steps(v, dt, horizon));
        let kernel = if let Some(shared) = &shared {
            // Its samples only as far as the horizon's check needs them (the taps are the run's).
            let (moving, ratio) = green.moving_for_run_on(shared, dt, horizon, super::model::MAX_TAIL_RATIO);
            ContactKernel::with_tail_ratio(moving, ratio, settings)
        } else {
            ContactKernel::new(green.moving_with(q, v, dt, horizon), settings)
        };
        let model = ModelPlan::Uniform(match (problem.bogie, method.solver) {
            // A bogie's loads are its own kernels' (the cross kernels hold both wheels').
            (Some(b), _) => Uniform {
                loads: None,
                fast_loads: None,
                cross: Some(Box::new(super::bogie::CrossKernels::new(
                    green,
                    q,
                    &kernel.moving,
                    v,
                    dt,
                    horizon,
                    b.bogie.axle_spacing_m,
                ))),
            },
            (None, SolverMethod::Literal) => Uniform {
                loads: Some(match q {
                    Quadrature::Product => LoadKernels::new(green, v, dt, horizon),
                    Quadrature::Corrected => load_kernels(green.moving_responses_with(q, &LOADS, v, dt, horizon)),
                }),
                fast_loads: None,
                cross: None,
            },
            (None, SolverMethod::Fast) => {
                let fast_loads = match &shared {
                    Some(shared) => FastLoads::for_loads_on(shared, green, v, dt, horizon, loads),
                    None => FastLoads::for_loads_with(q, green, v, dt, horizon, loads),
                };
                Uniform { loads: None, fast_loads, cross: None }
            }
        });
        Ok(SpeedPlan { key, kernel, model })
    }

    /// The plan of a run on discrete sleepers, around its kernels over a bay; its key is theirs
    /// (their speed, Δt, horizon, frequency grid and track).
    pub fn on_sleepers(discrete: track_discrete::DiscretePlan) -> SpeedPlan {
        let sleepers = &discrete.sleepers;
        let (green_max_frequency_hz, green_frequency_step_hz) = sleepers.frequency_grid_hz();
        let key = PlanKey {
            speed_m_s: discrete.speed_m_s,
            time_step_s: discrete.dt_s,
            green_horizon_s: sleepers.horizon_s(),
            green_max_frequency_hz,
            green_frequency_step_hz,
            time_quadrature: discrete.time_quadrature,
            track: *sleepers.track(),
            axle_spacing_m: None,
        };
        let moving = discrete.above_sleeper();
        SpeedPlan::keyed(key, moving, track_fast::FitSettings::default(), ModelPlan::Sleepers(discrete))
    }

    /// What the plan was made for.
    pub fn key(&self) -> &PlanKey {
        &self.key
    }

    /// The kernels over a bay, on discrete sleepers.
    pub fn discrete(&self) -> Option<&track_discrete::DiscretePlan> {
        match &self.model {
            ModelPlan::Sleepers(d) | ModelPlan::BogieSleepers(d, _) => Some(d),
            ModelPlan::Uniform(_) => None,
        }
    }

    /// The loads the plan's runs can report (the others are NaN in them).
    pub fn loads(&self) -> LoadSet {
        match &self.model {
            ModelPlan::Uniform(u) => match (&u.loads, &u.fast_loads) {
                (Some(_), _) => LoadSet { sleeper_forces: false, ..LoadSet::ALL },
                (None, Some(f)) => f.loads(),
                (None, None) => LoadSet::NONE,
            },
            ModelPlan::Sleepers(_) | ModelPlan::BogieSleepers(..) => {
                LoadSet { sleeper_displacement: false, pad_force: false, ballast_force: false, ..LoadSet::ALL }
            }
        }
    }

    /// The track loads' full kernels, when the plan has them (made for the literal method).
    pub fn load_kernels(&self) -> Option<&LoadKernels> {
        match &self.model {
            ModelPlan::Uniform(u) => u.loads.as_ref(),
            ModelPlan::Sleepers(_) | ModelPlan::BogieSleepers(..) => None,
        }
    }

    /// Does now what `method` would do on first use (the fast method's fit on a uniform track, or
    /// of the sleepers' kernels on a discrete one, which the track's plans share), so that the runs
    /// sharing the plan find it done.
    pub fn prepare(&self, method: &Method) {
        match (&self.model, method.solver) {
            (ModelPlan::Uniform(u), SolverMethod::Fast) => {
                self.fast_track();
                if let Some(cross) = &u.cross {
                    cross.prepare();
                }
            }
            (ModelPlan::BogieSleepers(d, bay), SolverMethod::Fast) => {
                // The bogie's sleeper fits: on the track's poles, or its own where those miss
                // (none: the direct sums).
                if let Ok(fits) = d.sleepers.fits() {
                    let _ = bay.fits(fits);
                }
            }
            (ModelPlan::Sleepers(d), SolverMethod::Fast) => {
                // A track without a fit runs the literal sums: nothing to report here.
                let _ = d.sleepers.fits();
            }
            (_, SolverMethod::Literal) => {}
        }
    }

    /// The sampled moving-contact Green's function. With [`Quadrature::Corrected`] on a uniform
    /// track (one wheel), its taps, and no samples unless the horizon's check needed them all
    /// (a run reads the taps; the samples were summed only for that check): use
    /// [`TrackGreen::moving_with`] for them.
    pub fn moving(&self) -> &MovingGreen {
        &self.kernel.moving
    }

    /// The fast method's convolution at rest, fitted on first use.
    pub fn fast_track(&self) -> &track_fast::FastTrack {
        self.kernel.fast_track()
    }
}

/// The four track loads in the order of [`LoadKernels`]' fields (as `loads.rs` computes them:
/// [`LoadKernels::new`] and [`LoadKernels::fast`] are these for [`Quadrature::Product`]).
const LOADS: [Response; 4] =
    [Response::RailBendingMoment, Response::SleeperDisplacement, Response::PadForce, Response::BallastForce];

/// The loads' kernels from [`LOADS`]' in order.
fn load_kernels(kernels: Vec<MovingGreen>) -> LoadKernels {
    let [moment, sleeper, pad, ballast]: [MovingGreen; 4] = kernels.try_into().expect("four loads");
    LoadKernels { moment, sleeper, pad, ballast }
}

/// A bogie's run on the plan (its key checked first): refused unless the plan holds the bogie's
/// cross kernels (a uniform track's plan made for a bogie).
pub(crate) fn dispatch_bogie(
    problem: &Problem,
    method: &Method,
    plan: &SpeedPlan,
    whole_history: bool,
    asked: LoadSet,
) -> Result<crate::Solution> {
    plan.key.check(problem, method)?;
    match &plan.model {
        ModelPlan::Uniform(Uniform { cross: Some(cross), .. }) => {
            super::bogie::solve(problem, method, &plan.kernel, cross, whole_history, asked)
        }
        ModelPlan::BogieSleepers(discrete, bay) => {
            track_discrete::solve_bogie(problem, method, discrete, bay, whole_history, asked)
        }
        _ => Err(Error::PlanMismatch {
            field: "vehicle_model".to_string(),
            plan: "one wheel".to_string(),
            run: "\"bogie\" (its plan needs the bogie's cross kernels: SpeedPlan::from_green)".to_string(),
        }),
    }
}

/// Runs the plan's track model for this run, once the plan's key is checked against it; of the
/// loads, only those `asked`.
pub(crate) fn dispatch<R: Record>(
    problem: &Problem,
    method: &Method,
    plan: &SpeedPlan,
    asked: LoadSet,
) -> Result<Run<R>> {
    plan.key.check(problem, method)?;
    match &plan.model {
        ModelPlan::Uniform(u) => u.solve(&plan.kernel, problem, method, asked),
        ModelPlan::Sleepers(d) | ModelPlan::BogieSleepers(d, _) => d.solve(&plan.kernel, problem, method, asked),
    }
}
