//! A linear vehicle of several bodies on springs and dampers, touching the rail at N contacts, and
//! its exact time stepping ([`MultiStepper`]).
//!
//! The vehicle is data, not code: a diagonal mass matrix, stiffness and damping matrices assembled
//! from the connections between the degrees of freedom, and the degree of freedom that each contact
//! pushes on. The two-mass vehicle of the paper and the bogie (docs/model.md, "the bogie") are two
//! such matrices, and a further vehicle (a second bogie, a whole car) is one more constructor, not a
//! new solver.
//!
//! The stepper works in the deviation from the vehicle's static equilibrium: the input at contact i
//! is u_i = P0 − P_i, the static load less the contact force, so a vehicle whose every contact
//! carries P0 stays at rest at 0, and the paper's start (P = 0 at t = 0) is the input u = P0.

use super::{Vehicle, VehicleModel};
use nalgebra::{DMatrix, DVector};

/// A spring and a damper in parallel, acting on one combination of the degrees of freedom: the
/// relative displacement r = Σ coupling_k·x_k, stored as the force −(k·r + c·ṙ) along `coupling`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// k (N/m).
    pub stiffness_n_m: f64,
    /// c (N·s/m).
    pub damping_n_s_m: f64,
    /// The weights of the relative displacement, one per degree of freedom (a lever arm in m for
    /// a rotation, 1 or −1 for a translation).
    pub coupling: Vec<f64>,
}

/// A linear vehicle: masses (or inertias) on the diagonal, stiffness and damping from its
/// connections, and the degree of freedom that each contact pushes on.
///
/// Invariant: every mass is finite and above 0, the matrices are n×n for n masses, and every
/// contact names one of the n degrees of freedom (checked by [`MultiBody::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MultiBody {
    mass: DVector<f64>,
    stiffness: DMatrix<f64>,
    damping: DMatrix<f64>,
    contact_dofs: Vec<usize>,
}

impl MultiBody {
    /// A vehicle of these masses (kg, or kg·m² for a rotation), connections and contacts (the
    /// index of the degree of freedom under each contact, in the contacts' order). `None` if a
    /// mass is not finite and above 0, a connection's coupling is not one weight per mass, or a
    /// contact names no degree of freedom.
    pub fn new(mass: Vec<f64>, connections: &[Connection], contact_dofs: Vec<usize>) -> Option<MultiBody> {
        let n = mass.len();
        let ok = mass.iter().all(|m| m.is_finite() && *m > 0.0)
            && connections.iter().all(|c| c.coupling.len() == n)
            && contact_dofs.iter().all(|&d| d < n);
        if !ok {
            return None;
        }
        let mut stiffness = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        for c in connections {
            let e = DVector::from_column_slice(&c.coupling);
            let outer = &e * e.transpose();
            stiffness += &outer * c.stiffness_n_m;
            damping += outer * c.damping_n_s_m;
        }
        Some(MultiBody { mass: DVector::from_vec(mass), stiffness, damping, contact_dofs })
    }

    /// The paper's vehicle as such a system: degrees of freedom [z_b, z_w], one contact on the
    /// wheel; the wheel-only model has a body of no consequence (1 kg on no spring), as in
    /// [`super::ExactStepper`].
    pub fn from_vehicle(vehicle: &Vehicle) -> MultiBody {
        let (mb, k, c) = match vehicle.model {
            VehicleModel::Vehicle | VehicleModel::Bogie => {
                (vehicle.body_mass_kg, vehicle.suspension_stiffness_n_m, vehicle.suspension_damping_n_s_m)
            }
            VehicleModel::WheelOnly => (1.0, 0.0, 0.0),
        };
        let suspension = Connection { stiffness_n_m: k, damping_n_s_m: c, coupling: vec![1.0, -1.0] };
        MultiBody::new(vec![mb, vehicle.wheel_mass_kg], &[suspension], vec![1])
            .expect("a validated vehicle has positive masses")
    }

    /// The number of degrees of freedom.
    pub fn dofs(&self) -> usize {
        self.mass.len()
    }

    /// The number of contacts.
    pub fn contacts(&self) -> usize {
        self.contact_dofs.len()
    }

    /// The degree of freedom under each contact.
    pub fn contact_dofs(&self) -> &[usize] {
        &self.contact_dofs
    }

    /// The undamped natural frequencies (Hz, ascending) with every contact on a spring of
    /// `contact_stiffness_n_m` to a rigid rail (the Hertz law linearised at the static load,
    /// 1.5·C_H^(2/3)·P0^(1/3)): the eigenvalues of M^(−1/2)·K·M^(−1/2).
    ///
    /// ```
    /// use wheelflat_core::vehicle::{Connection, MultiBody};
    /// // One 750 kg wheel on a 1.5e9 N/m contact spring: sqrt(k/m)/2π.
    /// let wheel = MultiBody::new(vec![750.0], &[], vec![0]).unwrap();
    /// let f = wheel.natural_frequencies_hz(1.5e9);
    /// assert!((f[0] - (1.5e9f64 / 750.0).sqrt() / std::f64::consts::TAU).abs() < 1e-9);
    /// ```
    pub fn natural_frequencies_hz(&self, contact_stiffness_n_m: f64) -> Vec<f64> {
        let mut k = self.stiffness.clone();
        for &d in &self.contact_dofs {
            k[(d, d)] += contact_stiffness_n_m;
        }
        let scale = self.mass.map(|m| 1.0 / m.sqrt());
        let s = DMatrix::from_fn(self.dofs(), self.dofs(), |i, j| scale[i] * k[(i, j)] * scale[j]);
        let mut f: Vec<f64> =
            s.symmetric_eigen().eigenvalues.iter().map(|w2| w2.max(0.0).sqrt() / std::f64::consts::TAU).collect();
        f.sort_by(f64::total_cmp);
        f
    }

    /// The first-order system ẋ = A·x + B·u, x = [displacements, velocities], u the contacts'
    /// inputs (N, pushing each contact's degree of freedom down).
    fn state_space(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.dofs();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut b = DMatrix::zeros(2 * n, self.contacts());
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..n {
                a[(n + i, j)] = -self.stiffness[(i, j)] / self.mass[i];
                a[(n + i, n + j)] = -self.damping[(i, j)] / self.mass[i];
            }
        }
        for (c, &d) in self.contact_dofs.iter().enumerate() {
            b[(n + d, c)] = 1.0 / self.mass[d];
        }
        (a, b)
    }
}

/// The contacts' wheel displacements at the next node, affine in the next contact forces:
/// z_i = `at_zero_force_m`[i] − Σ_j `compliance_m_n`[(i, j)]·P_j (the sign convention of
/// [`crate::side::Prediction`], one row per contact). The compliance is symmetric (reciprocity).
#[derive(Debug, Clone, PartialEq)]
pub struct Predictions {
    /// The displacement of each contact's degree of freedom if every next force were 0 (m).
    pub at_zero_force_m: DVector<f64>,
    /// How far contact i gives way per newton of the next force at contact j (m/N).
    pub compliance_m_n: DMatrix<f64>,
}

/// x⁺ = Φx + Γ₀u + Γ₁u⁺ over one interval, for inputs linear inside it, packed for the step:
/// [Φ | Γ₀ | Γ₁] by columns, each column's 2n rows padded with zeros to a multiple of 4, so that a
/// step is 2n + 2N column updates x⁺ += column·[x, u, u⁺]_j, each row summed in the columns'
/// order (no allocation, no matrix library in the loop, and the rows four at a time).
#[derive(Debug, Clone)]
struct Update {
    /// 2n + 2N columns of `rows` values.
    packed: Vec<f64>,
    /// 2n rounded up to a multiple of 4.
    rows: usize,
    /// Γ₁'s rows of the contacts' degrees of freedom (N × N, row-major): the compliance, the same
    /// at every step.
    compliance: Vec<f64>,
    /// Each of those rows' sum: the next node's response to P0 at every contact (m/N).
    compliance_sums: Vec<f64>,
    /// The rows of [Φ | Γ₀] of the contacts' degrees of freedom (N × (2n + N), row-major): each
    /// contact's displacement at zero next force, read in one contiguous pass.
    contact_rows: Vec<f64>,
}

impl Update {
    /// Van Loan: exp of [[A, B, 0], [0, 0, I/h], [0, 0, 0]]·h holds Φ and the two input blocks.
    fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, h: f64, contact_dofs: &[usize]) -> Update {
        let (s, m) = (a.nrows(), b.ncols());
        let mut big = DMatrix::zeros(s + 2 * m, s + 2 * m);
        big.view_mut((0, 0), (s, s)).copy_from(a);
        big.view_mut((0, s), (s, m)).copy_from(b);
        for c in 0..m {
            big[(s + c, s + m + c)] = 1.0 / h;
        }
        let e = (big * h).exp();
        let gamma_a = e.view((0, s), (s, m)).into_owned();
        let gamma_next = e.view((0, s + m), (s, m)).into_owned();
        let gamma_now = gamma_a - &gamma_next;
        let phi = e.view((0, 0), (s, s)).into_owned();
        let rows = s.div_ceil(4) * 4;
        let mut packed = vec![0.0; rows * (s + 2 * m)];
        for i in 0..s {
            for j in 0..s {
                packed[j * rows + i] = phi[(i, j)];
            }
            for k in 0..m {
                packed[(s + k) * rows + i] = gamma_now[(i, k)];
                packed[(s + m + k) * rows + i] = gamma_next[(i, k)];
            }
        }
        let compliance: Vec<f64> =
            contact_dofs.iter().flat_map(|&d| (0..m).map(move |k| (d, k))).map(|(d, k)| gamma_next[(d, k)]).collect();
        let compliance_sums = compliance.chunks(m.max(1)).map(|r| r.iter().sum()).collect();
        let contact_rows = contact_dofs
            .iter()
            .flat_map(|&d| (0..s + m).map(move |j| (d, j)))
            .map(|(d, j)| packed[j * rows + d])
            .collect();
        Update { packed, rows, compliance, compliance_sums, contact_rows }
    }
}

/// Steps a [`MultiBody`] exactly over Δt for contact forces that vary linearly inside each step
/// (and, once [`MultiStepper::enable_span`] is called, over spans of m steps).
#[derive(Debug, Clone)]
pub struct MultiStepper {
    step: Update,
    span: Option<Update>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    dt_s: f64,
    dofs: usize,
    contact_dofs: Vec<usize>,
    /// [x, u, u⁺]: the state (displacements, then velocities), the contacts' inputs at the last
    /// node, and at the next one (set by each step).
    x: Vec<f64>,
    /// The next state, as it is computed, padded as [`Update`]'s columns are (kept to reuse its
    /// memory).
    next: Vec<f64>,
    static_load_n: f64,
}

impl MultiStepper {
    /// A stepper at the static equilibrium for `static_load_n` at every contact, whose contact
    /// forces at t = 0 are `start_forces_n` (P0 each for a quiet start; 0 each for the paper's
    /// start, where the static load is applied at t = 0). Panics unless there is one force per
    /// contact.
    pub fn new(body: &MultiBody, dt_s: f64, static_load_n: f64, start_forces_n: &[f64]) -> MultiStepper {
        assert_eq!(start_forces_n.len(), body.contacts(), "one start force per contact");
        let (a, b) = body.state_space();
        let n = body.dofs();
        let mut x = vec![0.0; 2 * n + 2 * body.contacts()];
        for (u, p) in x[2 * n..].iter_mut().zip(start_forces_n) {
            *u = static_load_n - p;
        }
        MultiStepper {
            step: Update::new(&a, &b, dt_s, &body.contact_dofs),
            span: None,
            a,
            b,
            dt_s,
            dofs: n,
            contact_dofs: body.contact_dofs.clone(),
            x,
            next: vec![0.0; (2 * n).div_ceil(4) * 4],
            static_load_n,
        }
    }

    /// Makes the update over spans of `m_steps`·Δt, for [`MultiStepper::predict_span`].
    pub fn enable_span(&mut self, m_steps: usize) {
        self.span = Some(Update::new(&self.a, &self.b, self.dt_s * m_steps as f64, &self.contact_dofs));
    }

    /// The contacts' displacements at the next node, affine in the next forces.
    pub fn predict(&self) -> Predictions {
        self.predictions(false)
    }

    /// As [`MultiStepper::predict`], one span ahead. Panics unless a span is enabled.
    pub fn predict_span(&self) -> Predictions {
        self.predictions(true)
    }

    /// As [`MultiStepper::predict`] (one span ahead with `span`), without allocating: each
    /// contact's displacement at zero next force into `at_zero_force_m` (one per contact); returns
    /// the compliance, N×N row-major, as [`Predictions::compliance_m_n`] has it.
    pub fn predict_into(&self, span: bool, at_zero_force_m: &mut [f64]) -> &[f64] {
        let s = self.update(span);
        let (n, m) = (2 * self.dofs, self.contact_dofs.len());
        for ((z, row), sum) in
            at_zero_force_m.iter_mut().zip(s.contact_rows.chunks_exact(n + m)).zip(&s.compliance_sums)
        {
            // Φ·x + Γ₀·u, then Γ₁·u⁺ with u⁺ = P0 at every contact (the next forces 0).
            let free: f64 = self.x[..n + m].iter().zip(row).map(|(x, a)| a * x).sum();
            *z = free + sum * self.static_load_n;
        }
        &s.compliance
    }

    /// Advances one step with the next node's contact forces (one per contact); returns the
    /// displacements of every degree of freedom there.
    pub fn advance(&mut self, p_next: &[f64]) -> &[f64] {
        self.state_after(false, p_next)
    }

    /// As [`MultiStepper::advance`], over one span.
    pub fn advance_span(&mut self, p_next: &[f64]) -> &[f64] {
        self.state_after(true, p_next)
    }

    fn update(&self, span: bool) -> &Update {
        if span {
            self.span.as_ref().expect("span enabled")
        } else {
            &self.step
        }
    }

    fn predictions(&self, span: bool) -> Predictions {
        let m = self.contact_dofs.len();
        let mut at_zero = vec![0.0; m];
        let compliance = self.predict_into(span, &mut at_zero);
        Predictions {
            at_zero_force_m: DVector::from_vec(at_zero),
            compliance_m_n: DMatrix::from_row_slice(m, m, compliance),
        }
    }

    fn state_after(&mut self, span: bool, p_next: &[f64]) -> &[f64] {
        let (n, m) = (2 * self.dofs, self.contact_dofs.len());
        for (u, p) in self.x[n + m..].iter_mut().zip(p_next) {
            *u = self.static_load_n - p;
        }
        let s = if span { self.span.as_ref().expect("span enabled") } else { &self.step };
        // (`update` would borrow all of self.)
        multiply(&s.packed, s.rows, &self.x, &mut self.next);
        self.x[..n].copy_from_slice(&self.next[..n]);
        self.x.copy_within(n + m.., n);
        &self.x[..self.dofs]
    }
}

/// next = Σ_j column_j·x_j over the packed columns of `rows` values (a multiple of 4), each row
/// summed from 0 in the columns' order. With AVX2 the same operations, four rows at a time in
/// registers: the same bits.
fn multiply(packed: &[f64], rows: usize, x: &[f64], next: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::simd::level().has_avx2() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { multiply_avx2(packed, rows, x, next) };
        }
    }
    multiply_plain(packed, rows, x, next)
}

/// [`multiply_plain`] compiled for AVX2: the same operations, so the same bits.
///
/// # Safety
/// The CPU must support AVX2 ([`crate::simd::Level::has_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn multiply_avx2(packed: &[f64], rows: usize, x: &[f64], next: &mut [f64]) {
    multiply_plain(packed, rows, x, next)
}

#[inline(always)]
fn multiply_plain(packed: &[f64], rows: usize, x: &[f64], next: &mut [f64]) {
    // Four rows at a time, over every column: the four sums stay in one register.
    for (block, out) in next[..rows].chunks_exact_mut(4).enumerate() {
        let mut acc = [0.0; 4];
        for (column, &xj) in packed.chunks_exact(rows).zip(x) {
            let c = &column[4 * block..4 * block + 4];
            for k in 0..4 {
                acc[k] += c[k] * xj;
            }
        }
        out.copy_from_slice(&acc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::ExactStepper;

    fn paper_vehicle() -> Vehicle {
        Vehicle::new(VehicleModel::Vehicle, 1.0e5, 750.0, 10_000.0, 1.0e6, 2.0e4).unwrap()
    }

    #[test]
    fn the_two_mass_system_steps_as_the_exact_stepper() {
        let vehicle = paper_vehicle();
        let dt = 4.0e-5;
        let mut exact = ExactStepper::new(&vehicle, dt);
        let mut multi = MultiStepper::new(&MultiBody::from_vehicle(&vehicle), dt, 1.0e5, &[0.0]);
        let mut worst: f64 = 0.0;
        for n in 1..3000 {
            let t = n as f64 * dt;
            let (a, b) = (exact.predict_wheel(), multi.predict());
            worst = worst.max((a.compliance_m_n - b.compliance_m_n[(0, 0)]).abs() / a.compliance_m_n);
            worst = worst.max((a.at_zero_force_m - b.at_zero_force_m[0]).abs() / a.at_zero_force_m.abs().max(1e-6));
            // A force with an impact in it: anything smooth enough would do.
            let p = 1.0e5 * (1.0 - (-t * 300.0).exp()) + 5.0e4 * (-(((t - 0.05) / 2e-3).powi(2))).exp();
            let za = exact.advance(p);
            let zb = multi.advance(&[p]);
            let scale = za.wheel_m.abs().max(1e-6);
            worst = worst.max((za.wheel_m - zb[1]).abs() / scale).max((za.body_m - zb[0]).abs() / scale);
        }
        assert!(worst < 1e-9, "relative difference {worst:e}");
    }

    #[test]
    fn a_vehicle_carrying_its_static_load_stays_at_rest() {
        let body = MultiBody::from_vehicle(&paper_vehicle());
        let mut s = MultiStepper::new(&body, 4.0e-5, 1.0e5, &[1.0e5]);
        for _ in 0..1000 {
            let z = s.advance(&[1.0e5]);
            assert!(z.iter().all(|x| x.abs() < 1e-18));
        }
        // With 1 N less contact force, held, and nothing under the wheel, the whole vehicle falls
        // at 1/(Mw + Mb) m/s²: z = t²/(2(Mw + Mb)) once the suspension's transient has died out.
        let mut s = MultiStepper::new(&body, 1.0e-3, 1.0e5, &[1.0e5 - 1.0]);
        let mut z = vec![0.0; 2];
        for _ in 0..20_000 {
            z = s.advance(&[1.0e5 - 1.0]).to_vec();
        }
        let t: f64 = 20.0;
        let expected = t * t / (2.0 * 10_750.0);
        assert!((z[1] / expected - 1.0).abs() < 1e-3, "{} against {expected}", z[1]);
    }
}
