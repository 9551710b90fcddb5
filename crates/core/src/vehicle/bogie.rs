//! The bogie: two wheels on one rail, each on its primary suspension to a frame that bounces and
//! pitches, and the frame on the secondary suspension under its share of the car body
//! (docs/model.md, "the bogie"), as a [`MultiBody`].

use super::multibody::{Connection, MultiBody};

/// The bogie's parameters, per rail side (the case parameters of the same names).
///
/// Plain data: [`Bogie::multibody`] checks it. The defaults ([`Bogie::DEFAULT`]) are the China
/// Star power car's bogie (Zhai, Wang & Cai 2009) with the paper's wheel mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bogie {
    /// a, the distance from the leading wheel back to the trailing one (m).
    pub axle_spacing_m: f64,
    /// Mw, each wheel (kg).
    pub wheel_mass_kg: f64,
    /// k1, per wheel, between the wheel and the frame at ±a/2 from its centre (N/m).
    pub primary_stiffness_n_m: f64,
    /// c1, per wheel (N·s/m).
    pub primary_damping_n_s_m: f64,
    /// Mf, the half frame on this rail (kg).
    pub bogie_mass_kg: f64,
    /// Jf, the half frame's pitch inertia about its centre (kg·m²).
    pub bogie_pitch_inertia_kg_m2: f64,
    /// k2, between the frame's centre and the body (N/m).
    pub secondary_stiffness_n_m: f64,
    /// c2 (N·s/m).
    pub secondary_damping_n_s_m: f64,
    /// Mb, the body's share on this bogie side (kg).
    pub body_mass_kg: f64,
}

/// Which wheel of a bogie has the flat; the other is round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FlatWheel {
    /// The leading wheel, at x = V·t.
    Leading,
    /// The trailing wheel, at x = V·t − a.
    Trailing,
}

crate::choice::choice_names! { FlatWheel {
    Leading => "leading",
    Trailing => "trailing",
} }

impl FlatWheel {
    /// The flat wheel's contact in the [`MultiBody`]'s order (0 leading, 1 trailing).
    pub fn contact(self) -> usize {
        match self {
            FlatWheel::Leading => 0,
            FlatWheel::Trailing => 1,
        }
    }
}

/// The bogie's degrees of freedom, in the [`MultiBody`]'s order: the leading wheel z1, the
/// trailing wheel z2, the frame's bounce z_f, its pitch θ (positive nose-down) and the body z_b.
pub mod dof {
    /// z1, the leading wheel (m, down).
    pub const LEADING_WHEEL: usize = 0;
    /// z2, the trailing wheel (m, down).
    pub const TRAILING_WHEEL: usize = 1;
    /// z_f, the frame's centre (m, down).
    pub const FRAME: usize = 2;
    /// θ, the frame's pitch (rad, nose-down).
    pub const PITCH: usize = 3;
    /// z_b, the body (m, down).
    pub const BODY: usize = 4;
}

impl Bogie {
    /// The defaults, per rail side, with the body mass of a 100 kN static load (g = 10 m/s²).
    pub const DEFAULT: Bogie = Bogie {
        axle_spacing_m: 3.0,
        wheel_mass_kg: 750.0,
        primary_stiffness_n_m: 2.4e6,
        primary_damping_n_s_m: 3.0e4,
        bogie_mass_kg: 2815.0,
        bogie_pitch_inertia_kg_m2: 4744.0,
        secondary_stiffness_n_m: 0.886e6,
        secondary_damping_n_s_m: 4.5e4,
        body_mass_kg: 15_685.0,
    };

    /// The body's share when it is not given: 2·P0/g − 2·Mw − Mf with g = 10 m/s², so that the
    /// masses weigh what the two wheels carry.
    pub fn default_body_mass_kg(static_load_n: f64, wheel_mass_kg: f64, bogie_mass_kg: f64) -> f64 {
        2.0 * static_load_n / 10.0 - 2.0 * wheel_mass_kg - bogie_mass_kg
    }

    /// The bogie as a linear multi-body system, contacts [leading, trailing]; `None` unless every
    /// mass and inertia is finite and above 0 (the case checks every field with its name first).
    pub fn multibody(&self) -> Option<MultiBody> {
        let half = 0.5 * self.axle_spacing_m;
        let primary = |wheel: usize, arm: f64| {
            let mut e = vec![0.0; 5];
            e[wheel] = 1.0;
            e[dof::FRAME] = -1.0;
            e[dof::PITCH] = -arm;
            Connection {
                stiffness_n_m: self.primary_stiffness_n_m,
                damping_n_s_m: self.primary_damping_n_s_m,
                coupling: e,
            }
        };
        let secondary = Connection {
            stiffness_n_m: self.secondary_stiffness_n_m,
            damping_n_s_m: self.secondary_damping_n_s_m,
            coupling: vec![0.0, 0.0, 1.0, 0.0, -1.0],
        };
        let mass = vec![
            self.wheel_mass_kg,
            self.wheel_mass_kg,
            self.bogie_mass_kg,
            self.bogie_pitch_inertia_kg_m2,
            self.body_mass_kg,
        ];
        // The leading primary attaches at z_f + (a/2)·θ, the trailing one at z_f − (a/2)·θ.
        let connections = [primary(dof::LEADING_WHEEL, half), primary(dof::TRAILING_WHEEL, -half), secondary];
        MultiBody::new(mass, &connections, vec![dof::LEADING_WHEEL, dof::TRAILING_WHEEL])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::multibody::MultiStepper;

    /// The reference solver's earlier parameter set, for which it reports the modes on a rigid
    /// track (tests/data/reference/vehicle/README.md).
    fn earlier_set() -> Bogie {
        let (p0, mw, mf) = (1.0e5, 750.0, 1300.0);
        Bogie {
            axle_spacing_m: 2.5,
            wheel_mass_kg: mw,
            primary_stiffness_n_m: 1.2e6,
            primary_damping_n_s_m: 1.5e4,
            bogie_mass_kg: mf,
            bogie_pitch_inertia_kg_m2: 740.0,
            secondary_stiffness_n_m: 1.0e6,
            secondary_damping_n_s_m: 3.0e4,
            body_mass_kg: Bogie::default_body_mass_kg(p0, mw, mf),
        }
    }

    #[test]
    fn the_default_body_mass_is_the_documented_one() {
        assert_eq!(Bogie::default_body_mass_kg(1.0e5, 750.0, 2815.0), Bogie::DEFAULT.body_mass_kg);
    }

    #[test]
    fn the_modes_on_a_rigid_track_are_the_reference_solvers() {
        // The Hertz law linearised at P0: dP/dδ = 1.5·C_H^(2/3)·P0^(1/3).
        let (c_h, p0): (f64, f64) = (8.431831446e10, 1.0e5);
        let k_hertz = 1.5 * c_h.powf(2.0 / 3.0) * p0.cbrt();
        let f = earlier_set().multibody().unwrap().natural_frequencies_hz(k_hertz);
        // Body, frame bounce, frame pitch, and the two wheel-hop modes (printed to 3 decimals).
        let expected = [1.016, 8.164, 11.325, 212.734, 212.734];
        for (got, want) in f.iter().zip(expected) {
            assert!((got - want).abs() < 6e-4, "{f:?} against {expected:?}");
        }
    }

    #[test]
    fn the_compliance_between_the_wheels_is_reciprocal_and_small() {
        let body = Bogie::DEFAULT.multibody().unwrap();
        let mut s = MultiStepper::new(&body, 4.0e-5, 1.0e5, &[1.0e5, 1.0e5]);
        for n in 0..200 {
            let p = 1.0e5 + 1.0e4 * (n as f64 * 0.1).sin();
            s.advance(&[p, 1.0e5]);
        }
        let c = s.predict().compliance_m_n;
        assert!((c[(0, 1)] - c[(1, 0)]).abs() <= 1e-12 * c[(0, 0)], "{c}");
        // Over one step the wheel is a free mass: Δt²/(6·Mw) for a force linear in the step, and the
        // other wheel hardly feels it through the frame.
        let free = 4.0e-5f64.powi(2) / (6.0 * 750.0);
        assert!((c[(0, 0)] / free - 1.0).abs() < 1e-3, "{} against {free}", c[(0, 0)]);
        assert!(c[(0, 1)].abs() < 1e-6 * c[(0, 0)], "{c}");
    }
}
