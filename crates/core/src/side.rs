//! What each side of the contact (the vehicle above, the track below) tells the time loop at a
//! node: its displacement there, affine in the next contact force ([`Prediction`]), and its
//! displacements once the force is known ([`VehicleAt`], [`RailAt`]).
//!
//! These are plain values (public fields, no invariant) shared by the vehicle, the track models and the solver's time loop: they
//! sit below all three, so that none of them imports another to speak to the loop.

/// A side's displacement at the next node, affine in the next contact force P.
///
/// The sign convention, once for every side: P pushes the two sides apart, the rail down and the
/// wheel up (displacements are positive downward), so the rail's displacement is
/// `at_zero_force_m + compliance_m_n·P` and the wheel's `at_zero_force_m − compliance_m_n·P`, with
/// `compliance_m_n` > 0 for both. The Hertz deflection δ = z_w − w − z_r is then
/// (a_wheel − a_rail − z_r) − (c_wheel + c_rail)·P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The displacement at the next node if the next contact force were 0 (m).
    pub at_zero_force_m: f64,
    /// How far the side gives way, away from the contact, per newton of the next force (m/N).
    pub compliance_m_n: f64,
}

impl Prediction {
    /// From the pair (a, b) of a side's displacement a ± b·P.
    pub(crate) fn from_pair((at_zero_force_m, compliance_m_n): (f64, f64)) -> Prediction {
        Prediction { at_zero_force_m, compliance_m_n }
    }
}

/// The vehicle's displacements at a node, as a vehicle side gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleAt {
    /// z_b, the body's displacement (m), downward.
    pub body_m: f64,
    /// z_w, the wheel's displacement (m), downward.
    pub wheel_m: f64,
}

/// The rail's displacement under the wheel at a node, as a track side gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailAt {
    /// w, the rail's displacement at the contact (m), downward.
    pub rail_m: f64,
}
