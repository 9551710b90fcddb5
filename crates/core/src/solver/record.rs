//! Where the time loop puts each node's values: the whole [`History`] (for [`crate::solve`]), or
//! only what the summary reads ([`ForSummary`], for [`crate::solve_summary`]).

use super::loads::{give_column, take_buffer, AllLoads};
use crate::solution::History;

/// One node's values as the time loop records them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Step {
    /// t (s).
    pub t_s: f64,
    /// P (N).
    pub contact_force_n: f64,
    /// z_w (m).
    pub wheel_m: f64,
    /// z_b (m).
    pub body_m: f64,
    /// w under the wheel (m).
    pub rail_m: f64,
    /// z_r (m).
    pub flat_drop_m: f64,
    /// δ = z_w − w − z_r + η (m).
    pub hertz_deflection_m: f64,
    /// η, the rail's height at the contact (m).
    pub rail_height_m: f64,
}

impl Step {
    /// The values in the order of `History::columns_mut`: t, P, z_w, z_b, w, z_r, δ, η.
    pub(crate) fn in_column_order(self) -> [f64; 8] {
        [
            self.t_s,
            self.contact_force_n,
            self.wheel_m,
            self.body_m,
            self.rail_m,
            self.flat_drop_m,
            self.hertz_deflection_m,
            self.rail_height_m,
        ]
    }

    /// The straight line from `self` (f = 0) to `next` (f = 1), at time `t_s`.
    pub(crate) fn between(self, next: Step, f: f64, t_s: f64) -> Step {
        let at = |a: f64, b: f64| a + f * (b - a);
        Step {
            t_s,
            contact_force_n: at(self.contact_force_n, next.contact_force_n),
            wheel_m: at(self.wheel_m, next.wheel_m),
            body_m: at(self.body_m, next.body_m),
            rail_m: at(self.rail_m, next.rail_m),
            flat_drop_m: at(self.flat_drop_m, next.flat_drop_m),
            hertz_deflection_m: at(self.hertz_deflection_m, next.hertz_deflection_m),
            rail_height_m: at(self.rail_height_m, next.rail_height_m),
        }
    }
}

/// Where the time loop puts each step's values.
pub(crate) trait Record {
    /// Room for `n` steps, holding the state at t = 0 (eq. 11: all at rest, so P(0) = 0).
    fn at_rest(n: usize) -> Self;
    /// One step's values.
    fn push(&mut self, step: Step);
    /// P and δ at every step, for the summary.
    fn force_and_deflection(&self) -> (&[f64], &[f64]);
    /// Whether the whole history of the loads is kept (else only the steady passages' peaks are
    /// needed, and no sleeper displacement).
    const WHOLE_LOADS: bool;
    /// Takes the track loads at every step, once the loop is done.
    fn put_loads(&mut self, loads: AllLoads);
}

impl Record for History {
    fn at_rest(n: usize) -> Self {
        let mut h = History::default();
        for v in h.columns_mut() {
            v.reserve_exact(n);
            v.push(0.0);
        }
        h
    }
    fn push(&mut self, step: Step) {
        for (v, x) in self.columns_mut().into_iter().zip(step.in_column_order()) {
            v.push(x);
        }
    }
    fn force_and_deflection(&self) -> (&[f64], &[f64]) {
        (&self.contact_force_n, &self.hertz_deflection_m)
    }
    const WHOLE_LOADS: bool = true;
    fn put_loads(&mut self, AllLoads { at_contact: loads, sleepers }: AllLoads) {
        // A load not computed: NaN at every step (the history's columns all have its length).
        let n = self.t_s.len();
        let or_nan = |v: Option<Vec<f64>>| v.unwrap_or_else(|| vec![f64::NAN; n]);
        let (seat, ballast) = sleepers.map_or((None, None), |s| (Some(s.rail_seat), Some(s.ballast)));
        self.rail_bending_moment_nm = or_nan(loads.moment);
        self.sleeper_displacement_m = or_nan(loads.sleeper);
        self.pad_force_n_m = or_nan(loads.pad);
        self.ballast_force_n_m = or_nan(loads.ballast);
        self.rail_seat_force_n = or_nan(seat);
        self.sleeper_ballast_force_n = or_nan(ballast);
    }
}

/// Only what the summary reads: P and δ, in buffers of the thread's pool, given back when done
/// (as the loads' columns are), so that a sweep's runs allocate no large block each.
pub(crate) struct ForSummary {
    force: Vec<f64>,
    deflection: Vec<f64>,
}

impl Drop for ForSummary {
    fn drop(&mut self) {
        give_column(std::mem::take(&mut self.force));
        give_column(std::mem::take(&mut self.deflection));
    }
}

impl Record for ForSummary {
    fn at_rest(n: usize) -> Self {
        let mut r = ForSummary { force: take_buffer(n), deflection: take_buffer(n) };
        r.force.push(0.0);
        r.deflection.push(0.0);
        r
    }
    fn push(&mut self, step: Step) {
        self.force.push(step.contact_force_n);
        self.deflection.push(step.hertz_deflection_m);
    }
    fn force_and_deflection(&self) -> (&[f64], &[f64]) {
        (&self.force, &self.deflection)
    }
    const WHOLE_LOADS: bool = false;
    fn put_loads(&mut self, loads: AllLoads) {
        loads.recycle();
    }
}
