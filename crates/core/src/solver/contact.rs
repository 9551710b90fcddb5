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
