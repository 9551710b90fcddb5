//! The vehicle integrated exactly for a force that is linear inside each step.

use super::{Vehicle, VehicleModel};
use crate::side::{Prediction, VehicleAt};
use nalgebra::{Matrix4, Matrix6, Vector4};

/// Steps the vehicle's state x = [z_b, z_w, ż_b, ż_w] exactly over Δt for a wheel force
/// u = P0 − P that varies linearly inside the step.
///
/// The update x⁺ = Φx + Γ₀u + Γ₁u⁺ comes from one 6×6 matrix exponential (Van Loan's method), so
/// under-, critically and over-damped suspensions need no special cases. A second update over
/// m·Δt, made by [`ExactStepper::enable_span`], steps idle rolling: for a force linear over the
/// span it is the same as m steps of Δt, with no further error.
#[derive(Debug, Clone)]
pub struct ExactStepper {
    step: Step,
    span: Option<Step>,
    state: Vector4<f64>,
    u_now: f64,
    static_load_n: f64,
    /// The system matrix and Δt, kept to make the span's update.
    a: Matrix6<f64>,
    dt_s: f64,
}

/// x⁺ = Φx + Γ₀u + Γ₁u⁺ over one interval.
#[derive(Debug, Clone)]
struct Step {
    phi: Matrix4<f64>,
    gamma_now: Vector4<f64>,
    gamma_next: Vector4<f64>,
}

impl Step {
    /// Van Loan: exp of [[A, B, 0], [0, 0, 1/h], [0, 0, 0]]·h holds Φ and the two input columns.
    fn new(a: &Matrix6<f64>, h: f64) -> Step {
        let mut a = *a;
        a[(4, 5)] = 1.0 / h; // the force's slope inside the interval
        let e = (a * h).exp();
        let gamma_a = e.fixed_view::<4, 1>(0, 4).into_owned();
        let gamma_b = e.fixed_view::<4, 1>(0, 5).into_owned();
        Step { phi: e.fixed_view::<4, 4>(0, 0).into_owned(), gamma_now: gamma_a - gamma_b, gamma_next: gamma_b }
    }
}

impl ExactStepper {
    /// A stepper at rest (eq. 11), for steps of `dt_s`.
    pub fn new(vehicle: &Vehicle, dt_s: f64) -> ExactStepper {
        let mw = vehicle.wheel_mass_kg;
        // The wheel-only model is the same system with no suspension and no force on the body.
        let (mb, k, c) = match vehicle.model {
            VehicleModel::Vehicle | VehicleModel::Bogie => {
                (vehicle.body_mass_kg, vehicle.suspension_stiffness_n_m, vehicle.suspension_damping_n_s_m)
            }
            VehicleModel::WheelOnly => (1.0, 0.0, 0.0),
        };
        let mut a = Matrix6::<f64>::zeros();
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 0)] = -k / mb;
        a[(2, 1)] = k / mb;
        a[(2, 2)] = -c / mb;
        a[(2, 3)] = c / mb;
        a[(3, 0)] = k / mw;
        a[(3, 1)] = -k / mw;
        a[(3, 2)] = c / mw;
        a[(3, 3)] = -c / mw;
        a[(3, 4)] = 1.0 / mw; // B: the force acts on the wheel
        ExactStepper {
            step: Step::new(&a, dt_s),
            span: None,
            state: Vector4::zeros(),
            u_now: vehicle.static_load_n, // P(0) = 0, so u(0) = P0
            static_load_n: vehicle.static_load_n,
            a,
            dt_s,
        }
    }

    /// Makes the update over spans of `m_steps`·Δt, for [`ExactStepper::predict_span`].
    pub fn enable_span(&mut self, m_steps: usize) {
        self.span = Some(Step::new(&self.a, self.dt_s * m_steps as f64));
    }

    /// The wheel displacement at the next node, `at_zero_force_m − compliance_m_n·P_next`.
    pub fn predict_wheel(&self) -> Prediction {
        self.predict_with(&self.step)
    }

    /// Advances one step with the next node's contact force; returns z_b and z_w there.
    pub fn advance(&mut self, p_next: f64) -> VehicleAt {
        self.state_after(false, p_next)
    }

    /// As [`ExactStepper::predict_wheel`], for the node one span ahead, the force linear over the
    /// span. Panics unless [`ExactStepper::enable_span`] was called.
    pub fn predict_span(&self) -> Prediction {
        self.predict_with(self.span.as_ref().expect("span enabled"))
    }

    /// As [`ExactStepper::advance`], over one span.
    pub fn advance_span(&mut self, p_next: f64) -> VehicleAt {
        self.state_after(true, p_next)
    }

    fn predict_with(&self, s: &Step) -> Prediction {
        let base = (s.phi.row(1) * self.state)[0] + s.gamma_now[1] * self.u_now;
        Prediction { at_zero_force_m: base + s.gamma_next[1] * self.static_load_n, compliance_m_n: s.gamma_next[1] }
    }

    fn state_after(&mut self, span: bool, p_next: f64) -> VehicleAt {
        let s = if span { self.span.as_ref().expect("span enabled") } else { &self.step };
        let u_next = self.static_load_n - p_next;
        self.state = s.phi * self.state + s.gamma_now * self.u_now + s.gamma_next * u_next;
        self.u_now = u_next;
        VehicleAt { body_m: self.state[0], wheel_m: self.state[1] }
    }
}
