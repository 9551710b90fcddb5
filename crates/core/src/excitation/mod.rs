//! What excites a contact: the wheel's tread (its drop z_r, in time) and the rail's irregularity
//! (its height η, at the contact's own position), as MODEL.md's "wheel and rail irregularities"
//! and docs/irregularities.md state them. The contact deflection is δ = z_w − w − z_r + η(x_c).
//!
//! The design: one [`Excitation`] per contact. It holds the wheel's [`Flat`] (the paper's
//! shapes, whose drop is exactly [`Flat::drop_at`]), the exact rolling geometry of an out-of-round
//! outline ([`Outline`]: a measured tread, a polygon, or both), and the rail, shared by every
//! contact that runs on it (an `Arc`: a bogie's two wheels meet the same rail at their own
//! positions). The time loop asks it for (z_r, η) at a time and a contact position, and whether
//! both are exactly 0 over an interval (the fast method's idle spans need that).
//!
//! Everything here is pure: the tables a case names by file come in as text
//! ([`crate::Case::load_file`]), parsed in [`table`].

pub mod rail;
pub mod roughness;
pub mod table;
pub mod tread;

pub use rail::{Dip, RailIrregularity};
pub use roughness::{Roughness, RoughnessSpec, Spectrum};
pub use table::{FileParam, Table};
pub use tread::Outline;

use crate::flat::{Flat, FlatShape};
use std::sync::Arc;

/// The excitation of one contact: its wheel's tread and the rail it runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// The wheel's flat (the paper's shapes; for `profile` only its timing and span).
    pub(crate) flat: Flat,
    /// The out-of-round outline rolled exactly: a profile, a polygon, or both.
    pub(crate) outline: Option<Arc<Outline>>,
    /// The rail, shared.
    pub(crate) rail: Arc<RailIrregularity>,
    /// The contact's position at t = 0 (m): 0 for the single wheel (x_c = V·t); a bogie's trailing
    /// wheel, an axle spacing behind, has −a.
    pub(crate) contact_at_zero_m: f64,
}

impl Excitation {
    /// The paper's flat alone on a smooth rail: exactly what [`Flat::drop_at`] computes.
    pub fn flat_only(flat: Flat) -> Excitation {
        Excitation { flat, outline: None, rail: Arc::new(RailIrregularity::default()), contact_at_zero_m: 0.0 }
    }

    /// The contact's position x_c (m) at `t_s`: its position at t = 0 plus V·t.
    pub fn contact_position_m(&self, t_s: f64, speed_m_s: f64) -> f64 {
        self.contact_at_zero_m + speed_m_s * t_s
    }

    /// The wheel's flat.
    pub fn flat(&self) -> &Flat {
        &self.flat
    }

    /// The out-of-round outline, if any.
    pub fn outline(&self) -> Option<&Outline> {
        self.outline.as_deref()
    }

    /// The rail.
    pub fn rail(&self) -> &RailIrregularity {
        &self.rail
    }

    /// z_r (m) at time `t_s` for a wheel rolling at `speed_m_s`: the flat's drop (not for
    /// `profile`), plus the outline's, whose θ0 is at the bottom at the flat's first time.
    pub fn drop_at(&self, t_s: f64, speed_m_s: f64) -> f64 {
        match &self.outline {
            None => self.flat.drop_at(t_s, speed_m_s),
            Some(o) => {
                let along = o.drop_at_travel(speed_m_s * (t_s - self.flat.first_time_s));
                if self.flat.shape == FlatShape::Profile {
                    along
                } else {
                    self.flat.drop_at(t_s, speed_m_s) + along
                }
            }
        }
    }

    /// η (m) of the rail at the contact position `x_m`.
    pub fn rail_height_at(&self, x_m: f64) -> f64 {
        self.rail.height_at(x_m)
    }

    /// (z_r, η) at time `t_s`, the contact at `x_m`.
    pub fn at(&self, t_s: f64, x_m: f64, speed_m_s: f64) -> (f64, f64) {
        (self.drop_at(t_s, speed_m_s), self.rail_height_at(x_m))
    }

    /// Whether z_r and η are both exactly 0 all through [`t0_s`, `t1_s`], the contact at
    /// [`Excitation::contact_position_m`].
    pub fn quiet_between(&self, t0_s: f64, t1_s: f64, speed_m_s: f64) -> bool {
        let flat = self.flat.shape == FlatShape::Profile || self.flat.clear_between(t0_s, t1_s, speed_m_s);
        let tread = self.outline.as_ref().is_none_or(|o| {
            let t = self.flat.first_time_s;
            o.round_between(speed_m_s * (t0_s - t), speed_m_s * (t1_s - t))
        });
        flat && tread
            && self
                .rail
                .smooth_between(self.contact_position_m(t0_s, speed_m_s), self.contact_position_m(t1_s, speed_m_s))
    }
}
