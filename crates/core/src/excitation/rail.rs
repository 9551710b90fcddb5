//! The rail head's vertical irregularity η(x): a measured profile, a dipped weld or joint, and
//! roughness, summed. Positive where the rail is higher.

use super::roughness::Roughness;
use super::table::Table;
use std::sync::Arc;

/// A dipped weld or joint: η = −(e/2)(1 − cos(2π(x − x0)/L)) on x0 ≤ x ≤ x0 + L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dip {
    /// L (m).
    pub length_m: f64,
    /// e (m).
    pub depth_m: f64,
    /// x0 (m).
    pub position_m: f64,
}

impl Dip {
    /// η of the dip at x (m).
    pub fn height_at(&self, x_m: f64) -> f64 {
        let u = x_m - self.position_m;
        if !(0.0..=self.length_m).contains(&u) {
            return 0.0;
        }
        -0.5 * self.depth_m * (1.0 - (2.0 * std::f64::consts::PI * u / self.length_m).cos())
    }
}

/// The rail's irregularity: any of a profile table, a dip and a roughness realisation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RailIrregularity {
    /// η(x) from a table, linear between its points, 0 outside.
    pub(crate) profile: Option<Arc<Table>>,
    /// A dipped weld or joint.
    pub(crate) dip: Option<Dip>,
    /// A roughness realisation.
    pub(crate) roughness: Option<Roughness>,
}

impl RailIrregularity {
    /// Whether the rail is perfectly smooth (η = 0 everywhere).
    pub fn is_smooth(&self) -> bool {
        self.profile.is_none() && self.dip.is_none() && self.roughness.is_none()
    }

    /// The dip, if any.
    pub fn dip(&self) -> Option<Dip> {
        self.dip
    }

    /// The roughness realisation, if any.
    pub fn roughness(&self) -> Option<&Roughness> {
        self.roughness.as_ref()
    }

    /// η at x (m).
    pub fn height_at(&self, x_m: f64) -> f64 {
        let mut eta = 0.0;
        if let Some(t) = &self.profile {
            eta += profile_at(t, x_m);
        }
        if let Some(d) = &self.dip {
            eta += d.height_at(x_m);
        }
        if let Some(r) = &self.roughness {
            eta += r.height_at(x_m);
        }
        eta
    }

    /// Whether η is exactly 0 all through [`x0_m`, `x1_m`].
    pub fn smooth_between(&self, x0_m: f64, x1_m: f64) -> bool {
        if self.roughness.is_some() {
            return false;
        }
        let clear = |a: f64, b: f64| x1_m < a || x0_m > b;
        self.profile.as_ref().is_none_or(|t| clear(t.x[0], t.x[t.len() - 1]))
            && self.dip.is_none_or(|d| clear(d.position_m, d.position_m + d.length_m))
    }
}

/// A table's value at x, linear between its points and 0 outside.
fn profile_at(t: &Table, x: f64) -> f64 {
    let n = t.len();
    if !(x >= t.x[0] && x <= t.x[n - 1]) {
        return 0.0;
    }
    let i = t.x.partition_point(|&a| a <= x).clamp(1, n.max(2) - 1);
    if n == 1 {
        return t.y[0];
    }
    let (x0, x1, y0, y1) = (t.x[i - 1], t.x[i], t.y[i - 1], t.y[i]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}
