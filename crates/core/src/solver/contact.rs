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

/// The most sweeps [`solve_contacts`] takes before the step is declared failed.
pub const MAX_SWEEPS: usize = 50;

/// Solves the N coupled contact equations P_i = C_H·max(D_i − Σ_j c_ij·P_j, 0)^(3/2), P_i ≥ 0, for
/// the step's affine displacements (`compliance_m_n` is c, row-major, N×N), into `forces_n`
/// (which holds the last step's forces on entry); `deflection_guess_m` are the first sweep's
/// guesses of each Hertz deflection (as [`solve_contact`]'s `guess`, 0 for none).
///
/// By nonlinear Gauss-Seidel: each sweep solves contact i alone ([`solve_contact`]) with the other
/// forces as they stand. Each contact's force falls as another's rises, by at most
/// |c_ij|/c_ii per newton, so a sweep contracts the error by the largest such ratio: on one rail
/// the contacts are metres apart and couple over one step only through the vehicle and the rail's
/// far field, a ratio below 10⁻⁶ (the tests), and two or three sweeps reach the roundoff. Loss of
/// contact at any of them is the equation's own branch (P_i = 0). Refused (`Err(sweeps)`) when a
/// ratio is 1/2 or above, or the sweeps do not settle to 10⁻¹² of the largest force.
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
            let sweeps = solve_contacts(&d, &c, ch, &[0.0; 2], &mut p).unwrap();
            assert!(residual(&d, &c, ch, &p) < 1e-10, "{d:?}: {p:?}");
            assert!(sweeps <= 6, "{sweeps} sweeps");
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
    fn a_coupling_too_strong_to_contract_is_refused() {
        let mut p = [0.0; 2];
        assert!(solve_contacts(&[1e-4, 1e-4], &[1e-9, 6e-10, 6e-10, 1e-9], 8.4318e10, &[0.0; 2], &mut p).is_err());
    }
}
