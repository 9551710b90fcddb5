//! The periodic track at one frequency: the bay matrix's Floquet subspaces, and the response to a
//! unit force anywhere, with every sleeper to infinity.

use super::rail::{FreeRail, RailField, Waves};
use super::{ContactQuantity, DiscreteTrack, Mat2, Mat4, PeriodicResponse, Vec2, Vec4};
use num_complex::Complex64;

/// A two-dimensional invariant subspace of the bay matrix C: an orthonormal basis (4 × 2) and C
/// restricted to it (2 × 2, C·basis = basis·cell).
#[derive(Debug, Clone)]
pub(super) struct Subspace {
    pub(super) basis: [Vec4; 2],
    pub(super) cell: Mat2,
}

impl Subspace {
    /// The range of the rank-2 matrix `n`, by Gram-Schmidt on its columns, largest first.
    pub(super) fn range_of(n: &Mat4, c: &Mat4) -> Subspace {
        let cols: Vec<Vec4> = (0..4).map(|k| n.column(k).into_owned()).collect();
        Subspace::spanned_by(&cols, c)
    }

    /// The subspace spanned by `vectors` (rank 2, invariant under `c`), by Gram-Schmidt, largest
    /// first.
    pub(super) fn spanned_by(vectors: &[Vec4], c: &Mat4) -> Subspace {
        let first = vectors.iter().max_by(|a, b| a.norm().total_cmp(&b.norm())).expect("vectors");
        let q1 = first / Complex64::from(first.norm());
        let second =
            vectors.iter().map(|v| v - q1 * q1.dotc(v)).max_by(|a, b| a.norm().total_cmp(&b.norm())).expect("vectors");
        let q2 = second / Complex64::from(second.norm());
        let basis = [q1, q2];
        let cell = Mat2::from_fn(|i, k| basis[i].dotc(&(c * basis[k])));
        Subspace { basis, cell }
    }

    pub(super) fn state(&self, coords: &Vec2) -> Vec4 {
        self.basis[0] * coords[0] + self.basis[1] * coords[1]
    }
}

/// The periodic track at one frequency: the free rail, the sleeper's jump and the Floquet subspaces
/// of the bay matrix. Shared by every load position at that frequency.
#[derive(Debug, Clone)]
pub(super) struct Bays {
    pub(super) track: DiscreteTrack,
    pub(super) omega: f64,
    pub(super) rail: RailField,
    /// κ = K_s·a³/EI: the sleeper adds κ·w to the state's Q·a³/EI.
    pub(super) kappa: Complex64,
    /// States right of a sleeper that decay to the right: C restricted has |μ| < 1.
    pub(super) right: Subspace,
    /// States right of a sleeper that decay to the left: C restricted has |μ| > 1.
    pub(super) left: Subspace,
    /// The inverse of `left.cell`: one bay to the left.
    pub(super) left_back: Mat2,
}

/// The Floquet multipliers of a symplectic 4 × 4 matrix: its characteristic polynomial is
/// μ⁴ − aμ³ + bμ² − aμ + 1, so t = μ + 1/μ solves t² − at + (b − 2) = 0 and μ² − tμ + 1 = 0.
/// Returns the two with |μ| ≤ 1, then their inverses.
pub(super) fn floquet_multipliers(c: &Mat4) -> ([Complex64; 2], [Complex64; 2]) {
    let a = c.trace();
    let b = (a * a - (c * c).trace()) / 2.0;
    let disc = (a * a - 4.0 * (b - 2.0)).sqrt();
    let t1 = if (a + disc).norm() >= (a - disc).norm() { (a + disc) / 2.0 } else { (a - disc) / 2.0 };
    let t2 = if t1.norm() > 0.0 { (b - 2.0) / t1 } else { a - t1 };
    let split = |t: Complex64| {
        let s = (t * t - 4.0).sqrt();
        let big = if (t + s).norm() >= (t - s).norm() { (t + s) / 2.0 } else { (t - s) / 2.0 };
        (1.0 / big, big)
    };
    let ((s1, g1), (s2, g2)) = (split(t1), split(t2));
    ([s1, s2], [g1, g2])
}

impl Bays {
    pub(super) fn new(track: &DiscreteTrack, omega: f64) -> Bays {
        let ei = track.track.bending_stiffness();
        let rail = RailField::new(track, omega);
        let kappa = track.sleeper_stiffness(omega) * rail.state_length_m().powi(3) / ei;
        let t = rail.transfer(1.0).map(Complex64::from);
        let c = jump(kappa) * t;
        let (_, growing) = floquet_multipliers(&c);
        let id = Mat4::identity();
        // (C − μ₃)(C − μ₄) annihilates the growing waves: its range is the decaying subspace. Its
        // two directions have sizes of one order, (μ − μ₃)(μ − μ₄) ≈ μ₃ for both decaying μ.
        let right = Subspace::range_of(&((c - id * growing[0]) * (c - id * growing[1])), &c);
        // The left-decaying waves are the right-decaying ones mirrored about a sleeper:
        // (w, θ, M, Q)(x) → (w, −θ, M, −Q)(−x), and the state right of a sleeper mirrors the state
        // left of it, P⁻¹·y. (The range of (C − μ₁)(C − μ₂) would do too, but there the growing
        // evanescent wave outweighs the other by |μ₃|² (4·10⁷ at 10 kHz), which costs those digits.)
        let mirror = Mat4::from_diagonal(&Vec4::new(1.0.into(), (-1.0).into(), 1.0.into(), (-1.0).into()));
        let mirrored = mirror * jump(-kappa);
        let left = Subspace::spanned_by(&[mirrored * right.basis[0], mirrored * right.basis[1]], &c);
        // Singular only where the method does not hold (a bay longer than `max_spacing_m`, which
        // the tabulations refuse): then the response is not finite, as at a pinned-pinned edge.
        let left_back =
            left.cell.try_inverse().unwrap_or_else(|| Mat2::from_element(Complex64::new(f64::NAN, f64::NAN)));
        Bays { track: *track, omega, rail, kappa, right, left, left_back }
    }

    /// The state's component of `quantity`, and its scale to the quantity (per newton).
    pub(super) fn component(&self, quantity: ContactQuantity) -> (usize, f64) {
        let a = self.rail.state_length_m();
        match quantity {
            ContactQuantity::Displacement => (0, 1.0),
            ContactQuantity::BendingMoment => (2, self.track.track.bending_stiffness() / (a * a)),
        }
    }

    /// The state jump of a unit downward force: −a³/EI on Q·a³/EI.
    pub(super) fn unit_load(&self) -> Vec4 {
        let a = self.rail.state_length_m();
        Vec4::new(0.0.into(), 0.0.into(), 0.0.into(), (-a.powi(3) / self.track.track.bending_stiffness()).into())
    }

    pub(super) fn load(&self, load_position_m: f64) -> PeriodicResponse {
        let (j, e) = self.track.bay_of(load_position_m);
        let load = self.unit_load();
        let p = jump(self.kappa);
        // The state right of sleeper j+1 is C·s₀ + P·T(1 − e)·load, s₀ the state right of sleeper j:
        // D·α − G·(C_G·β) = P·T(1 − e)·load, with s₀ = G·β and the state right of j+1 = D·α.
        let r = p * (self.rail.transfer(1.0 - e).map(Complex64::from) * load);
        let (dv, gv) = (&self.right.basis, &self.left.basis);
        let a = Mat4::from_columns(&[dv[0], dv[1], -gv[0], -gv[1]]);
        let x = a.lu().solve(&r).unwrap_or_else(|| Vec4::from_element(Complex64::new(f64::NAN, f64::NAN)));
        let right = Vec2::new(x[0], x[1]);
        let left = self.left_back * Vec2::new(x[2], x[3]);
        let after_load = self.rail.transfer(e).map(Complex64::from) * self.left.state(&left) + load;
        PeriodicResponse { bays: self.clone(), load_sleeper: j, load_in_bay: e, left, right, after_load }
    }
}

/// aⁿ by repeated squaring (a's eigenvalues are inside the unit circle, so the powers only shrink).
pub(super) fn power(mut a: Mat2, mut n: u64) -> Mat2 {
    let mut p = Mat2::identity();
    while n > 0 {
        if n & 1 == 1 {
            p *= a;
        }
        a = a * a;
        n >>= 1;
    }
    p
}

/// The sleeper's point matrix: Q·a³/EI gains κ·w.
pub(super) fn jump(kappa: Complex64) -> Mat4 {
    let mut p = Mat4::identity();
    p[(3, 0)] = kappa;
    p
}

impl PeriodicResponse {
    /// The angular frequency (rad/s).
    pub fn omega(&self) -> f64 {
        self.bays.omega
    }

    /// The state just right of sleeper `j` (after its jump).
    pub(super) fn state_after_sleeper(&self, j: i64) -> Vec4 {
        let m = j - self.load_sleeper;
        if m <= 0 {
            self.bays.left.state(&(power(self.bays.left_back, m.unsigned_abs()) * self.left))
        } else {
            self.bays.right.state(&(power(self.bays.right.cell, (m - 1) as u64) * self.right))
        }
    }

    /// The state at `x_m`: from the sleeper behind it, or from the load when it is between the two.
    pub(super) fn state_at(&self, x_m: f64) -> (Vec4, f64) {
        let (j, l) = self.bays.track.bay_of(x_m);
        if j == self.load_sleeper && l >= self.load_in_bay {
            (self.after_load, l - self.load_in_bay)
        } else {
            (self.state_after_sleeper(j), l)
        }
    }

    /// The rail's displacement at `x_m` (m/N): G(x, ξ, ω).
    pub fn displacement(&self, x_m: f64) -> Complex64 {
        let (y, l) = self.state_at(x_m);
        self.bays.rail.displacement_row(l).iter().zip(y.iter()).map(|(r, y)| r * y).sum()
    }

    /// The rail's bending moment at `x_m` (N·m/N), sagging positive: −EI·∂²G/∂x² (Euler), −EI·∂θ/∂x
    /// (Timoshenko).
    pub fn bending_moment(&self, x_m: f64) -> Complex64 {
        let (y, l) = self.state_at(x_m);
        let moment = (self.bays.rail.transfer(l).map(Complex64::from) * y)[2];
        let a = self.bays.rail.state_length_m();
        moment * self.bays.track.track.bending_stiffness() / (a * a)
    }

    /// The displacements at x₀, x₀ + Δx, …, `count` points (m/N), appended to `out`.
    #[cfg(test)]
    pub(super) fn displacements_along(&self, x0_m: f64, step_m: f64, count: usize, out: &mut Vec<Complex64>) {
        self.field_along(ContactQuantity::Displacement, x0_m, step_m, count, out)
    }

    /// `quantity` at x₀, x₀ + Δx, …, `count` points (per newton), appended to `out`. Right of the
    /// load's bay the bay states are carried along one bay at a time, not recomputed; inside a bay the
    /// state is carried from point to point by the free rail's T(Δx/d), one 4 × 4 product a point
    /// (its rounding grows as the evanescent wave does across the bay, as a direct evaluation's).
    pub(super) fn field_along(
        &self,
        quantity: ContactQuantity,
        x0_m: f64,
        step_m: f64,
        count: usize,
        out: &mut Vec<Complex64>,
    ) {
        let rail = &self.bays.rail;
        let (component, scale) = self.bays.component(quantity);
        let step = rail.transfer(step_m / self.bays.track.sleeper_spacing_m).map(Complex64::from);
        // The right-decaying coordinates of the state right of sleeper `j`, for j > the load's, and
        // that state.
        let mut cache = (self.load_sleeper + 1, self.right, self.bays.right.state(&self.right));
        // The stretch of free rail the last point was on (its bay, and whether after the load), and
        // the state there.
        let mut stretch = None;
        let mut state = Vec4::zeros();
        for k in 0..count {
            let x = x0_m + step_m * k as f64;
            let (j, l) = self.bays.track.bay_of(x);
            let after_load = j == self.load_sleeper && l >= self.load_in_bay;
            if stretch == Some((j, after_load)) {
                state = step * state;
            } else {
                let (y, l) = if after_load {
                    (self.after_load, l - self.load_in_bay)
                } else if j >= cache.0 {
                    while cache.0 < j {
                        cache.0 += 1;
                        cache.1 = self.bays.right.cell * cache.1;
                    }
                    cache.2 = self.bays.right.state(&cache.1);
                    (cache.2, l)
                } else {
                    (self.state_after_sleeper(j), l)
                };
                state = rail.transfer(l).map(Complex64::from) * y;
                stretch = Some((j, after_load));
            }
            out.push(state[component] * scale);
        }
    }

    /// The field along x₀ + k·Δx, k = 0..`count`, x₀ the load's position and Δx ≥ 0, as the free
    /// rail's `waves`: for each stretch of free rail (after the load in its bay, then bay by bay) that
    /// holds lags, calls `visit` with those lags and each wave's amplitude at the first of them
    /// ([`Waves::parts`] turns them into a quantity's); at lag k of the stretch wave w's amplitude is
    /// that times e^(k_w·(k − k₀)·Δx/d). The
    /// decaying and travelling waves' amplitudes come from the state at the stretch's start, the
    /// growing ones' from the state at its end (left of the next sleeper), so that neither is
    /// carried against its decay: their rounding stays that of those states.
    pub(super) fn wave_stretches(
        &self,
        waves: &Waves,
        x0_m: f64,
        step_m: f64,
        count: usize,
        mut visit: impl FnMut(std::ops::Range<usize>, [Complex64; 4]),
    ) {
        let bays = &self.bays;
        // Left of a sleeper: the state right of it less the sleeper's jump.
        let before_sleeper = |mut y: Vec4| {
            let w = y[0];
            y[3] -= bays.kappa * w;
            y
        };
        let mut j = self.load_sleeper;
        // The right-decaying coordinates of the state right of sleeper j + 1.
        let mut coords = self.right;
        // The state at the stretch's start, and its place in the bay.
        let (mut start, mut start_at) = (self.after_load, self.load_in_bay);
        let mut k0 = 0;
        while k0 < count {
            let k1 = self.lags_in_bay(j, x0_m, step_m, count, k0);
            let next = bays.right.state(&coords);
            if k1 > k0 {
                let (_, l0) = bays.track.bay_of(x0_m + step_m * k0 as f64);
                let (from_start, from_end) = (waves.inverse * start, waves.inverse * before_sleeper(next));
                let amplitudes = std::array::from_fn(|w| {
                    let k = waves.exponents[w];
                    if k.re > 0.0 {
                        from_end[w] * (k * (l0 - 1.0)).exp()
                    } else {
                        from_start[w] * (k * (l0 - start_at)).exp()
                    }
                });
                visit(k0..k1, amplitudes);
            }
            (j, k0) = (j + 1, k1);
            (start, start_at) = (next, 0.0);
            coords = bays.right.cell * coords;
        }
    }

    /// [`PeriodicResponse::wave_stretches`] for a receiver `offset_m` ahead of the load (behind it
    /// when below 0): along ξ + offset + k·Δx, ξ = `load_m` the load's position. At offset 0 it is
    /// [`PeriodicResponse::wave_stretches`] itself, the same bits.
    pub(super) fn wave_stretches_at(
        &self,
        waves: &Waves,
        load_m: f64,
        offset_m: f64,
        step_m: f64,
        count: usize,
        visit: impl FnMut(std::ops::Range<usize>, [Complex64; 4]),
    ) {
        if offset_m == 0.0 {
            self.wave_stretches(waves, load_m, step_m, count, visit)
        } else {
            self.wave_stretches_from(waves, load_m + offset_m, step_m, count, visit)
        }
    }

    /// [`PeriodicResponse::wave_stretches`] along x₀ + k·Δx from any x₀ (Δx ≥ 0), not only the
    /// load's: a receiver a fixed distance ahead of or behind a moving load (a bogie's other
    /// wheel). Its stretches of free rail are the bays it crosses, the load's bay split at the load:
    /// before it, from the sleeper to the load (its end state the one just left of the load), and
    /// after it. Each stretch's amplitudes come from its exact end states as there.
    pub(super) fn wave_stretches_from(
        &self,
        waves: &Waves,
        x0_m: f64,
        step_m: f64,
        count: usize,
        mut visit: impl FnMut(std::ops::Range<usize>, [Complex64; 4]),
    ) {
        let bays = &self.bays;
        let track = &bays.track;
        let before_sleeper = |mut y: Vec4| {
            let w = y[0];
            y[3] -= bays.kappa * w;
            y
        };
        // A point's stretch: its bay, and whether it is after the load in the load's bay.
        let stretch = |k: usize| {
            let (j, l) = track.bay_of(x0_m + step_m * k as f64);
            (j, j == self.load_sleeper && l >= self.load_in_bay)
        };
        let mut k0 = 0;
        while k0 < count {
            let (j, after) = stretch(k0);
            let before_load = j == self.load_sleeper && !after;
            // The end of the stretch's lags: a guess from its end, corrected by the points' own bays.
            let end_m = if before_load {
                track.sleeper_position_m(j) + self.load_in_bay * track.sleeper_spacing_m
            } else {
                track.sleeper_position_m(j + 1)
            };
            let mut k1 = if step_m > 0.0 {
                ((end_m - x0_m) / step_m).ceil().clamp(k0 as f64 + 1.0, count as f64) as usize
            } else {
                count
            };
            while k1 > k0 + 1 && stretch(k1 - 1) != (j, after) {
                k1 -= 1;
            }
            while k1 < count && stretch(k1) == (j, after) {
                k1 += 1;
            }
            // The states at the stretch's ends and their places in the bay.
            let (start, start_at, end, end_at) = if after {
                (self.after_load, self.load_in_bay, before_sleeper(self.state_after_sleeper(j + 1)), 1.0)
            } else if before_load {
                (self.state_after_sleeper(j), 0.0, self.after_load - bays.unit_load(), self.load_in_bay)
            } else {
                (self.state_after_sleeper(j), 0.0, before_sleeper(self.state_after_sleeper(j + 1)), 1.0)
            };
            let (_, l0) = track.bay_of(x0_m + step_m * k0 as f64);
            let (from_start, from_end) = (waves.inverse * start, waves.inverse * end);
            let amplitudes = std::array::from_fn(|w| {
                let k = waves.exponents[w];
                if k.re > 0.0 {
                    from_end[w] * (k * (l0 - end_at)).exp()
                } else {
                    from_start[w] * (k * (l0 - start_at)).exp()
                }
            });
            visit(k0..k1, amplitudes);
            k0 = k1;
        }
    }

    /// The end of the lags k ≥ `k0` (up to `count`) whose points x₀ + k·Δx are in bay `j` or before.
    pub(super) fn lags_in_bay(&self, j: i64, x0_m: f64, step_m: f64, count: usize, k0: usize) -> usize {
        if !(step_m > 0.0) {
            return count;
        }
        let t = &self.bays.track;
        let bay = |k: usize| t.bay_of(x0_m + step_m * k as f64).0;
        let guess = ((t.sleeper_position_m(j + 1) - x0_m) / step_m).ceil();
        let mut k = guess.clamp(k0 as f64, count as f64) as usize;
        while k > k0 && bay(k - 1) > j {
            k -= 1;
        }
        while k < count && bay(k) <= j {
            k += 1;
        }
        k
    }

    /// The rail's displacement above sleeper `j` (m/N).
    pub fn rail_displacement_at_sleeper(&self, j: i64) -> Complex64 {
        self.state_after_sleeper(j)[0]
    }

    /// The displacement of sleeper `j`'s mass (m/N).
    pub fn sleeper_displacement(&self, j: i64) -> Complex64 {
        let (pad, below) = self.bays.track.sleeper_layers(self.bays.omega);
        self.rail_displacement_at_sleeper(j) * pad / (pad + below)
    }

    /// Sleeper `j`'s rail-seat force (N/N), compression positive: the pad's force
    /// (kr·d + iω·cr·d)·(w_j − z_j) = K_s·w_j.
    pub fn rail_seat_force(&self, j: i64) -> Complex64 {
        self.rail_displacement_at_sleeper(j) * self.bays.track.sleeper_stiffness(self.bays.omega)
    }

    /// The ballast's force under sleeper `j` (N/N), compression positive: (kb·d + iω·cb·d)·z_j.
    pub fn ballast_force(&self, j: i64) -> Complex64 {
        let t = &self.bays.track;
        let ballast = Complex64::new(t.track.ballast_stiffness_n_m2, self.bays.omega * t.track.ballast_damping_n_s_m2)
            * t.sleeper_spacing_m;
        self.sleeper_displacement(j) * ballast
    }

    /// Sleeper `j`'s rail-seat and ballast forces (N/N): [`PeriodicResponse::rail_seat_force`] and
    /// [`PeriodicResponse::ballast_force`], the same values, the rail's state at the sleeper found once.
    pub(super) fn sleeper_forces(&self, j: i64) -> (Complex64, Complex64) {
        let t = &self.bays.track;
        let omega = self.bays.omega;
        let w = self.rail_displacement_at_sleeper(j);
        let (pad, below) = t.sleeper_layers(omega);
        let ballast = Complex64::new(t.track.ballast_stiffness_n_m2, omega * t.track.ballast_damping_n_s_m2)
            * t.sleeper_spacing_m;
        (w * t.sleeper_stiffness(omega), w * pad / (pad + below) * ballast)
    }

    /// The sleeper behind the load (the load is in [x_j, x_j + d)).
    pub fn load_sleeper(&self) -> i64 {
        self.load_sleeper
    }
}
