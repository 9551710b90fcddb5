//! The convolution of eq. 22 with the closed-form Green's matrix, as the paper evaluates it.

use super::Vehicle;
use crate::side::{Prediction, VehicleAt};

/// Σᵢ ∫ g(tₙ − τ) u(τ) dτ over the steps, with u and the node-sampled g both linear in each step.
///
/// The entries of g_v are a ramp t plus a multiple of φ(t), and the node values of both obey linear
/// recurrences (φ's: S((k+1)Δ) = 2C·S(kΔ) − S((k−1)Δ)). So the paper's O(n) sum at step n is
/// carried as a few running sums, updated in O(1): the same quadrature and the same result.
#[derive(Debug, Clone)]
pub struct GreenSum {
    dt: f64,
    /// (body, wheel) weights of the ramp and φ parts of g_v's second column.
    ramp_w: [f64; 2],
    phi_w: [f64; 2],
    /// φ's recurrence φ_k = c1 φ_{k−1} + c2 φ_{k−2}, and φ(Δ), φ(2Δ).
    c1: f64,
    c2: f64,
    phi1: f64,
    phi2: f64,
    static_load_n: f64,
    n: usize,
    sums: Sums,
}

/// The running sums after n steps.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    /// u at the last node.
    u: f64,
    /// Ramp part: Σ mᵢ, Σ tᵢ mᵢ, Σ eᵢ with mᵢ the step's impulse.
    m: f64,
    tm: f64,
    e: f64,
    /// A_n, A_{n−1} (kernel φ_{k+1}, input p) and B_n, B_{n−1} (kernel φ_k, input q).
    a: [f64; 2],
    b: [f64; 2],
    /// The last step's p and q: the force's two node weights, Δ(2u₋ + u)/6 and Δ(u₋ + 2u)/6.
    p: f64,
    q: f64,
}

impl GreenSum {
    /// The sum at rest (eq. 11), for steps of `dt_s`.
    pub fn new(vehicle: &Vehicle, dt_s: f64) -> GreenSum {
        let m = vehicle.total_mass_kg();
        let (ramp_w, phi_w, c1, c2, phi1, phi2) = match vehicle.relative_mode() {
            None => ([0.0, 1.0 / m], [0.0, 0.0], 0.0, 0.0, 0.0, 0.0),
            Some(mode) => {
                let decay = (-mode.alpha * dt_s).exp();
                let ratio = vehicle.body_mass_kg / vehicle.wheel_mass_kg;
                (
                    [1.0 / m, 1.0 / m],
                    [-1.0 / m, ratio / m],
                    2.0 * decay * mode.step_cosine(dt_s),
                    -decay * decay,
                    mode.phi(dt_s),
                    mode.phi(2.0 * dt_s),
                )
            }
        };
        // P(0) = 0, so the force on the wheel starts at u(0) = P0.
        let sums = Sums { u: vehicle.static_load_n, ..Sums::default() };
        GreenSum { dt: dt_s, ramp_w, phi_w, c1, c2, phi1, phi2, static_load_n: vehicle.static_load_n, n: 0, sums }
    }

    /// The sums one step on, for the next node's force `u`, and (z_b, z_w) there.
    fn next(&self, u: f64) -> (Sums, f64, f64) {
        let (d, s) = (self.dt, &self.sums);
        let t = (self.n + 1) as f64 * d;
        let m_i = 0.5 * d * (s.u + u);
        let (m, tm, e) = (s.m + m_i, s.tm + t * m_i, s.e + d * d * (2.0 * s.u + u) / 6.0);
        let p = d * (2.0 * s.u + u) / 6.0;
        let q = d * (s.u + 2.0 * u) / 6.0;
        let a = self.c1 * s.a[0] + self.c2 * s.a[1] + self.phi1 * p + (self.phi2 - self.c1 * self.phi1) * s.p;
        let b = self.c1 * s.b[0] + self.c2 * s.b[1] + self.phi1 * s.q;
        let ramp = t * m - tm + e;
        let phi = a + b;
        let next = Sums { u, m, tm, e, a: [a, s.a[0]], b: [b, s.b[0]], p, q };
        (next, self.ramp_w[0] * ramp + self.phi_w[0] * phi, self.ramp_w[1] * ramp + self.phi_w[1] * phi)
    }

    /// The wheel displacement at the next node, `at_zero_force_m − compliance_m_n·P_next`.
    pub fn predict_wheel(&self) -> Prediction {
        let at_zero = self.next(self.static_load_n).2;
        let at_one = self.next(self.static_load_n - 1.0).2;
        Prediction { at_zero_force_m: at_zero, compliance_m_n: at_zero - at_one }
    }

    /// Advances one step with the next node's contact force; returns z_b and z_w there.
    pub fn advance(&mut self, p_next: f64) -> VehicleAt {
        let (sums, zb, zw) = self.next(self.static_load_n - p_next);
        self.sums = sums;
        self.n += 1;
        VehicleAt { body_m: zb, wheel_m: zw }
    }
}
