//! The per-step contact equation.

/// The most iterations the per-step solve may take before the step is declared failed.
pub const MAX_ITERATIONS: usize = 60;

/// Solves P = C_H·max(D − c·P, 0)^(3/2) for P ≥ 0 (eq. 8 with the step's affine displacements).
///
/// With s = sqrt(δ) the equation is f(s) = s² + κs³ − D = 0, κ = c·C_H: increasing and convex on
/// s ≥ 0, with exactly one root in [0, min(√D, (D/κ)^(1/3))] when D > 0, and P = 0 (contact lost)
/// when D ≤ 0. Newton's method is kept inside that bracket, falling back to bisection when a step
/// would leave it. `guess` is the last step's δ. Returns the number of iterations on failure.
///
/// ```
/// use wheelflat_core::solver::solve_contact;
/// let (d, c, ch) = (1e-4, 1e-9, 8.4318e10);
/// let p = solve_contact(d, c, ch, 0.0).unwrap();
/// assert!((p - ch * (d - c * p).powf(1.5)).abs() < 1e-9 * p);
/// assert_eq!(solve_contact(-1e-6, c, ch, 0.0).unwrap(), 0.0);
/// ```
pub fn solve_contact(d: f64, c: f64, c_h: f64, guess: f64) -> Result<f64, usize> {
    if !(d > 0.0) {
        return if d.is_nan() { Err(0) } else { Ok(0.0) };
    }
    let kappa = c * c_h;
    let top = d.sqrt(); // f(√D) = κD^(3/2) > 0
    let (mut lo, mut hi) = (0.0_f64, top);
    let mut s = if guess > 0.0 { guess.sqrt().min(top) } else { top };
    for i in 1..=MAX_ITERATIONS {
        let fs = s * s * (1.0 + kappa * s) - d;
        if fs == 0.0 {
            return Ok(c_h * s * s * s);
        }
        if fs < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let step = fs / (s * (2.0 + 3.0 * kappa * s));
        let next = s - step;
        if next > lo && next < hi {
            // Newton converges quadratically here: a step below 1e-9 leaves an error near 1e-18.
            if step.abs() <= 1e-9 * next {
                return Ok(c_h * next * next * next);
            }
            s = next;
        } else {
            s = 0.5 * (lo + hi);
            if hi - lo <= 4.0 * f64::EPSILON * hi {
                return Ok(c_h * s * s * s);
            }
        }
        if i == MAX_ITERATIONS {
            break;
        }
    }
    Err(MAX_ITERATIONS)
}

/// The most Newton iterations [`solve_contacts`] takes (over every active set it tries) before it
/// falls back to Gauss-Seidel sweeps; the most sweeps those take before the step is declared failed.
pub const MAX_SWEEPS: usize = 50;

/// Solves the N coupled contact equations P_i = C_H·max(D_i − Σ_j c_ij·P_j, 0)^(3/2), P_i ≥ 0, for
/// the step's affine displacements (`compliance_m_n` is c, row-major, N×N), into `forces_n`
/// (which holds the last step's forces on entry); `deflection_guess_m` are the guesses of each
/// Hertz deflection (as [`solve_contact`]'s `guess`, 0 for none). Returns the Newton iterations
/// taken.
///
/// By Newton's method on the N equations together, in s_i = sqrt(δ_i) as the scalar solve
/// ([`solve_contact`]) is: for the contacts in contact (the active set),
/// F_i(s) = s_i² + Σ_j κ_ij·s_j³ − D_i = 0, κ = C_H·c, whose Jacobian is the convolution and
/// vehicle slopes' matrix times the Hertz derivatives, J_ij = 2s_i·[i = j] + 3κ_ij·s_j². Each
/// iterate is kept inside its contact's bracket (0, sqrt(D_i − Σ_{j≠i} c_ij·P_j)], halving towards
/// the bound it would leave. A contact out of contact has P_i = 0 and its row drops out: the
/// active set starts from the forces on entry, drops a contact whose bracket closes (the others
/// lift it off), and takes in one the others' forces leave in contact, until it settles. With N = 1
/// this is the scalar solve's Newton. Should Newton not settle within [`MAX_SWEEPS`]
/// iterations, nonlinear Gauss-Seidel on the scalar solve finishes the step (each sweep contracts
/// the error by the largest ratio |c_ij|/c_ii).
///
/// Refused (`Err`) when a row's off-diagonal compliances sum to half its diagonal or more (the
/// contacts would be coupled too strongly for the solution to be the one the scalar solve
/// continues), or when neither method settles to 10⁻¹² of the largest force.
///
/// ```
/// use wheelflat_core::solver::{solve_contact, solve_contacts};
/// let (d, c, ch) = ([1e-4, -1e-6], [1e-9, 1e-15, 1e-15, 1e-9], 8.4318e10);
/// let mut p = [0.0; 2];
/// solve_contacts(&d, &c, ch, &[0.0; 2], &mut p).unwrap();
/// assert_eq!(p[1], 0.0); // the second wheel is off the rail
/// assert!((p[0] - solve_contact(d[0], c[0], ch, 0.0).unwrap()).abs() < 1e-9 * p[0]);
/// ```
pub fn solve_contacts(
    d: &[f64],
    compliance_m_n: &[f64],
    c_h: f64,
    deflection_guess_m: &[f64],
    forces_n: &mut [f64],
) -> Result<usize, usize> {
    let n = d.len();
    assert!(
        compliance_m_n.len() == n * n && forces_n.len() == n && deflection_guess_m.len() == n,
        "N displacements, N×N compliances, N guesses, N forces"
    );
    let c = |i: usize, j: usize| compliance_m_n[i * n + j];
    for i in 0..n {
        let off: f64 = (0..n).filter(|&j| j != i).map(|j| c(i, j).abs()).sum();
        if !(off < 0.5 * c(i, i)) {
            return Err(0);
        }
    }
    if d.iter().any(|x| x.is_nan()) {
        return Err(0);
    }
    // Up to four contacts on the stack, each count its own copy of the loop (unrolled, as a hand
    // solve would be); more in one allocation.
    let done = match n {
        1 => newton_of::<1>(d, compliance_m_n, c_h, deflection_guess_m, forces_n),
        2 => newton_of::<2>(d, compliance_m_n, c_h, deflection_guess_m, forces_n),
        3 => newton_of::<3>(d, compliance_m_n, c_h, deflection_guess_m, forces_n),
        4 => newton_of::<4>(d, compliance_m_n, c_h, deflection_guess_m, forces_n),
        _ => {
            let mut scratch = vec![0.0; n * n + 5 * n];
            let (jacobian, rest) = scratch.split_at_mut(n * n);
            let (s, rest) = rest.split_at_mut(n);
            let (step, rest) = rest.split_at_mut(n);
            let (active, rest) = rest.split_at_mut(n);
            let (p, free) = rest.split_at_mut(n);
            let w = Newton { jacobian, s, step, active, p, free };
            newton(n, d, compliance_m_n, c_h, deflection_guess_m, forces_n, w)
        }
    };
    #[cfg(test)]
    COUNTS.with(|counts| {
        let [solves, iterations, fallbacks] = counts.get();
        counts.set(match done {
            Some(i) => [solves + 1, iterations + i, fallbacks],
            None => [solves, iterations, fallbacks + 1],
        });
    });
    match done {
        Some(iterations) => Ok(iterations),
        None => gauss_seidel(d, compliance_m_n, c_h, deflection_guess_m, forces_n),
    }
}

#[cfg(test)]
thread_local! {
    /// This thread's [`solve_contacts`] calls that Newton settled, their iterations, and the calls
    /// that fell back to the sweeps (for the tests).
    static COUNTS: std::cell::Cell<[usize; 3]> = const { std::cell::Cell::new([0; 3]) };
}

/// [`newton`] for N contacts, its working memory on the stack.
fn newton_of<const N: usize>(d: &[f64], c: &[f64], c_h: f64, guess: &[f64], forces_n: &mut [f64]) -> Option<usize> {
    let mut jacobian = [[0.0; N]; N];
    let (mut s, mut step, mut active, mut p, mut free) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    let w = Newton {
        jacobian: jacobian.as_flattened_mut(),
        s: &mut s,
        step: &mut step,
        active: &mut active,
        p: &mut p,
        free: &mut free,
    };
    newton(N, &d[..N], &c[..N * N], c_h, &guess[..N], &mut forces_n[..N], w)
}

/// [`newton`]'s working memory, N values each (the Jacobian N×N, row-major): s; the step; 1.0 for
/// each active contact, 0.0 otherwise; the forces C_H·s³ of the active contacts; and each
/// contact's free deflection, D_i less the other contacts' forces' share.
struct Newton<'a> {
    jacobian: &'a mut [f64],
    s: &'a mut [f64],
    step: &'a mut [f64],
    active: &'a mut [f64],
    p: &'a mut [f64],
    free: &'a mut [f64],
}

/// The Newton solve of [`solve_contacts`] for `n` contacts; `None` if it does not settle (the
/// forces are then left as they were on entry). Inlined, so that a constant `n` unrolls it.
#[inline(always)]
fn newton(n: usize, d: &[f64], c: &[f64], c_h: f64, guess: &[f64], forces_n: &mut [f64], w: Newton) -> Option<usize> {
    let Newton { jacobian, s, step, active, p, free } = w;
    // free_i = D_i − Σ_{j≠i} c_ij·P_j for the forces `p`.
    let free_of = |p: &[f64], free: &mut [f64]| {
        for i in 0..n {
            let others: f64 = (0..n).filter(|&j| j != i).map(|j| c[i * n + j] * p[j]).sum();
            free[i] = d[i] - others;
        }
    };
    // The start: in contact where the others' forces on entry leave the contact closed.
    free_of(forces_n, free);
    for i in 0..n {
        let top = free[i];
        active[i] = if top > 0.0 { 1.0 } else { 0.0 };
        s[i] = if !(top > 0.0) {
            0.0
        } else if guess[i] > 0.0 {
            guess[i].sqrt().min(top.sqrt())
        } else {
            top.sqrt()
        };
    }
    let mut iterations = 0;
    // Each pass settles Newton on one active set; a change of the set starts another.
    for _pass in 0..=2 * n + 1 {
        let mut settled = false;
        while iterations < MAX_SWEEPS {
            iterations += 1;
            for j in 0..n {
                p[j] = active[j] * c_h * s[j] * s[j] * s[j];
            }
            free_of(p, free);
            // A contact the others lift off leaves the active set.
            let mut dropped = false;
            for i in 0..n {
                if active[i] > 0.0 && !(free[i] > 0.0) {
                    active[i] = 0.0;
                    s[i] = 0.0;
                    dropped = true;
                }
            }
            if dropped {
                continue;
            }
            if active.iter().all(|&a| a == 0.0) {
                settled = true;
                break;
            }
            // F_i = s_i² + Σ_j κ_ij·s_j³ − D_i and J over the active set; an inactive row is the
            // identity, its step 0.
            for i in 0..n {
                let row = &mut jacobian[i * n..(i + 1) * n];
                if active[i] == 0.0 {
                    row.fill(0.0);
                    row[i] = 1.0;
                    step[i] = 0.0;
                    continue;
                }
                for j in 0..n {
                    row[j] = 3.0 * c_h * c[i * n + j] * active[j] * s[j] * s[j];
                }
                row[i] += 2.0 * s[i];
                step[i] = s[i] * s[i] + c[i * n + i] * p[i] - free[i];
            }
            if !solve_linear(jacobian, step, n) {
                return None;
            }
            // Quadratic convergence: a relative step below 1e-9 leaves an error near 1e-18.
            let mut converged = true;
            for i in 0..n {
                if active[i] == 0.0 {
                    continue;
                }
                // The root lies in (0, sqrt(free_i)) for the others' forces as they stand.
                let next = s[i] - step[i];
                if next > 0.0 && next * next <= free[i] {
                    converged &= step[i].abs() <= 1e-9 * next;
                    s[i] = next;
                } else if next.is_nan() {
                    return None;
                } else {
                    // Halve the way to the bound the step would cross.
                    s[i] = if next > 0.0 { 0.5 * (s[i] + free[i].sqrt()) } else { 0.5 * s[i] };
                    converged = false;
                }
            }
            if converged {
                settled = true;
                break;
            }
        }
        if !settled {
            return None;
        }
        // A contact out of the set that the others' forces leave closed comes back in.
        for j in 0..n {
            p[j] = active[j] * c_h * s[j] * s[j] * s[j];
        }
        free_of(p, free);
        let mut added = false;
        for i in 0..n {
            if active[i] == 0.0 && free[i] > 0.0 {
                active[i] = 1.0;
                s[i] = free[i].sqrt();
                added = true;
            }
        }
        if !added {
            forces_n.copy_from_slice(p);
            return Some(iterations);
        }
    }
    None
}

/// Solves J·x = b in place (`b` becomes x), J row-major n×n (overwritten): by Cramer's rule for
/// n ≤ 2, by Gaussian elimination with partial pivoting above; false if J is singular.
#[inline(always)]
fn solve_linear(j: &mut [f64], b: &mut [f64], n: usize) -> bool {
    match n {
        1 => {
            b[0] /= j[0];
            return j[0] != 0.0;
        }
        2 => {
            let det = j[0] * j[3] - j[1] * j[2];
            let (b0, b1, inverse) = (b[0], b[1], 1.0 / det);
            b[0] = (b0 * j[3] - b1 * j[1]) * inverse;
            b[1] = (j[0] * b1 - j[2] * b0) * inverse;
            return det != 0.0 && det.is_finite();
        }
        _ => {}
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&a, &b| j[a * n + col].abs().total_cmp(&j[b * n + col].abs())).unwrap_or(col);
        if !(j[pivot * n + col] != 0.0) {
            return false;
        }
        if pivot != col {
            for k in 0..n {
                j.swap(pivot * n + k, col * n + k);
            }
            b.swap(pivot, col);
        }
        let diag = j[col * n + col];
        for row in col + 1..n {
            let factor = j[row * n + col] / diag;
            if factor != 0.0 {
                for k in col..n {
                    j[row * n + k] -= factor * j[col * n + k];
                }
                b[row] -= factor * b[col];
            }
        }
    }
    for row in (0..n).rev() {
        let tail: f64 = (row + 1..n).map(|k| j[row * n + k] * b[k]).sum();
        b[row] = (b[row] - tail) / j[row * n + row];
    }
    true
}

/// Nonlinear Gauss-Seidel over the contacts, each solved alone by [`solve_contact`] with the other
/// forces as they stand: [`solve_contacts`]' fallback. Returns the sweeps taken.
fn gauss_seidel(
    d: &[f64],
    compliance_m_n: &[f64],
    c_h: f64,
    deflection_guess_m: &[f64],
    forces_n: &mut [f64],
) -> Result<usize, usize> {
    let n = d.len();
    let c = |i: usize, j: usize| compliance_m_n[i * n + j];
    for sweep in 1..=MAX_SWEEPS {
        let mut change: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for i in 0..n {
            let others: f64 = (0..n).filter(|&j| j != i).map(|j| c(i, j) * forces_n[j]).sum();
            let d_i = d[i] - others;
            // Later sweeps start from the deflection at the force just found: a step or two.
            let guess = if sweep == 1 { deflection_guess_m[i] } else { d_i - c(i, i) * forces_n[i] };
            let p = solve_contact(d_i, c(i, i), c_h, guess).map_err(|_| sweep)?;
            change = change.max((p - forces_n[i]).abs());
            largest = largest.max(p);
            forces_n[i] = p;
        }
        if change <= 1e-12 * largest || largest == 0.0 {
            return Ok(sweep);
        }
    }
    Err(MAX_SWEEPS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(d: &[f64], c: &[f64], ch: f64, p: &[f64]) -> f64 {
        let n = d.len();
        (0..n)
            .map(|i| {
                let delta = d[i] - (0..n).map(|j| c[i * n + j] * p[j]).sum::<f64>();
                (p[i] - ch * delta.max(0.0).powf(1.5)).abs() / p.iter().cloned().fold(1.0, f64::max)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn coupled_contacts_solve_their_equations_in_and_out_of_contact() {
        let ch = 8.4318e10;
        // A coupling far stronger than one rail's (10⁻³ of the diagonal), to make it count.
        let c = [1.0e-9, 1.0e-12, 1.0e-12, 1.2e-9];
        for d in [[1e-4, 2e-4], [1e-4, -1e-7], [-1e-7, 3e-5], [-1e-6, -1e-6], [5e-5, 1e-9]] {
            let mut p = [0.0; 2];
            let iterations = solve_contacts(&d, &c, ch, &[0.0; 2], &mut p).unwrap();
            assert!(residual(&d, &c, ch, &p) < 1e-10, "{d:?}: {p:?}");
            // From the bracket's top (no guess): Newton's few steps, not the fallback's sweeps.
            assert!(iterations <= 8, "{iterations} iterations");
            for i in 0..2 {
                // Out of contact exactly when the other force lifts this rail's contact off.
                let lifted = d[i] - c[2 * i + 1 - i] * p[1 - i] <= 0.0;
                assert_eq!(p[i] == 0.0, lifted, "{d:?}: {p:?}");
            }
        }
        // Uncoupled, each contact is the scalar equation's own root (to the roundoff: the second
        // sweep starts Newton from another guess).
        let mut p = [0.0; 2];
        solve_contacts(&[1e-4, 2e-4], &[1e-9, 0.0, 0.0, 1.2e-9], ch, &[0.0; 2], &mut p).unwrap();
        let alone = solve_contact(1e-4, 1e-9, ch, 0.0).unwrap();
        assert!((p[0] - alone).abs() <= 1e-14 * alone, "{} against {alone}", p[0]);
    }

    #[test]
    fn newton_finds_the_gauss_seidel_solution_for_three_contacts_and_any_start() {
        let ch = 8.4318e10;
        // Three contacts, coupled far more than on one rail, one of them lifted off by the others
        // in the second case; started from forces that put the wrong contacts out of contact.
        let c = [1.0e-9, 2.0e-12, -1.0e-12, 2.0e-12, 1.1e-9, 3.0e-12, -1.0e-12, 3.0e-12, 0.9e-9];
        for (d, start) in [
            ([1e-4, 8e-5, 1.2e-4], [0.0, 1e6, 0.0]),
            ([1e-4, 1e-7, 1e-4], [1e6, 0.0, 1e6]),
            ([1e-4, 3e-7, 1e-4], [1e6, 0.0, 1e6]),
            ([-1e-6, -1e-6, -1e-6], [1e5, 1e5, 1e5]),
        ] {
            let mut newton = start;
            let iterations = solve_contacts(&d, &c, ch, &[0.0; 3], &mut newton).unwrap();
            assert!(iterations <= 12, "{d:?}: {iterations} iterations");
            let mut sweeps = start;
            gauss_seidel(&d, &c, ch, &[0.0; 3], &mut sweeps).unwrap();
            for i in 0..3 {
                assert!((newton[i] - sweeps[i]).abs() <= 1e-11 * 1e5, "{d:?}: {newton:?} against {sweeps:?}");
                assert_eq!(newton[i] == 0.0, sweeps[i] == 0.0, "{d:?}: {newton:?} against {sweeps:?}");
            }
            assert!(residual(&d, &c, ch, &newton) < 1e-10, "{d:?}: {newton:?}");
        }
        // Six contacts (the solve kept off the stack), one of them lifted off: as the sweeps.
        let n = 6;
        let c6: Vec<f64> =
            (0..n * n).map(|k| if k / n == k % n { 1.0e-9 } else { 1.0e-12 * ((k % 5) as f64 - 2.0) }).collect();
        let d6 = [1e-4, 2e-4, 5e-5, 1e-9, 8e-5, 1.5e-4];
        let (mut newton, mut sweeps) = ([0.0; 6], [0.0; 6]);
        solve_contacts(&d6, &c6, ch, &[0.0; 6], &mut newton).unwrap();
        gauss_seidel(&d6, &c6, ch, &[0.0; 6], &mut sweeps).unwrap();
        for i in 0..n {
            assert!((newton[i] - sweeps[i]).abs() <= 1e-6, "{newton:?} against {sweeps:?}");
        }
        assert_eq!(newton[3], 0.0, "{newton:?}");
        // The others lift the second contact off at D_2 = 10⁻⁷ m, not at 3·10⁻⁷ m.
        let mut p = [1e6, 0.0, 1e6];
        solve_contacts(&[1e-4, 1e-7, 1e-4], &c, ch, &[0.0; 3], &mut p).unwrap();
        assert_eq!(p[1], 0.0);
        let mut p = [1e6, 0.0, 1e6];
        solve_contacts(&[1e-4, 3e-7, 1e-4], &c, ch, &[0.0; 3], &mut p).unwrap();
        assert!(p[1] > 0.0, "{p:?}");
    }

    #[test]
    fn a_bogies_steps_take_newton_few_iterations_and_never_the_sweeps() {
        // The flat wheel stays on the rail at 5 m/s and leaves it for 0.76 ms at 40 m/s; from the
        // extrapolated deflections Newton takes about two iterations a step (1.98 and 2.03).
        for (v, max_mean) in [(5.0, 3.0), (40.0, 3.0)] {
            COUNTS.with(|c| c.set([0; 3]));
            let case = crate::Case {
                vehicle_model: crate::VehicleModel::Bogie,
                speed_m_s: v,
                flat_passages: Some(2),
                ..crate::Case::default()
            };
            let (problem, method) = case.resolve().unwrap();
            let s = crate::solve(&problem, &method).unwrap();
            let [solves, iterations, fallbacks] = COUNTS.with(|c| c.get());
            assert_eq!((solves, fallbacks), (s.solved_steps, 0), "at {v} m/s");
            assert_eq!(s.summary.loss_of_contact_s > 0.0, v == 40.0, "at {v} m/s");
            let mean = iterations as f64 / solves as f64;
            eprintln!("{v} m/s: {solves} solves, {mean:.3} Newton iterations each");
            assert!(mean <= max_mean, "{mean} iterations a step at {v} m/s");
        }
    }

    #[test]
    fn a_coupling_too_strong_to_contract_is_refused() {
        let mut p = [0.0; 2];
        assert!(solve_contacts(&[1e-4, 1e-4], &[1e-9, 6e-10, 6e-10, 1e-9], 8.4318e10, &[0.0; 2], &mut p).is_err());
    }
}
