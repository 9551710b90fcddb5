//! The wheel's tread: the drop of the wheel centre as an out-of-round outline rolls without slip
//! on a straight rail (MODEL.md's exact rigid rolling).
//!
//! The outline is ρ(θ) = R + Δr(θ). When the direction β (a material angle) points down, the
//! centre sits at H(β) = max over θ of ρ(θ)·cos(θ − β): the support function of the outline, which
//! is the support function of its convex hull. The hull is built once from the outline densified
//! to at most [`MAX_STEP_RAD`] between points (the points lie on the outline, so the hull is within
//! R·Δθ²/8 ≈ 5·10⁻¹⁰ m of the exact one), and the support function is then exact on it, piece by
//! piece: pivoting about a hull vertex (r, θ_k), H = r·cos(β − θ_k); or rolling on an arc of
//! constant radius r, H = r. The centre advances dx = H·dβ, integrated in closed form on every
//! piece (r·sin for a pivot, r·Δβ on an arc), so that the drop z_r = R − H at a centre position is
//! found by a binary search and one square root, with no tabulation in time and no
//! interpolation error. On a round part of the tread (Δr exactly 0) the drop is exactly 0.

use std::f64::consts::PI;

/// The largest angle between two points of the densified outline (rad).
pub const MAX_STEP_RAD: f64 = 1.0e-4;

/// One piece of the support function over a turn.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    /// The radius of the vertex pivoted about, or of the arc (m).
    r: f64,
    /// The vertex's angle (rad), unwrapped; NaN on an arc.
    theta: f64,
    /// The piece's first β (rad), unwrapped.
    b0: f64,
    /// Whether it is an arc of constant radius (else a pivot about a vertex).
    arc: bool,
}

/// An out-of-round outline and its exact rolling geometry.
#[derive(Clone, PartialEq)]
pub struct Outline {
    /// R (m).
    radius_m: f64,
    /// The pieces over one turn, in increasing β.
    pieces: Vec<Piece>,
    /// The centre's travel X at the start of each piece, from 0; one more at the end: the rolled
    /// length of one turn.
    x_start: Vec<f64>,
    /// X where β = θ0, the angle at the bottom at `first_flat_time_s`.
    x_ref_m: f64,
    /// The X intervals in [0, perimeter) where the drop is not exactly 0, merged, in order.
    busy: Vec<(f64, f64)>,
    /// The largest drop (m).
    max_drop_m: f64,
}

impl std::fmt::Debug for Outline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Outline(R = {:?} m, {} pieces, rolled length {:?} m, start X {:?} m)",
            self.radius_m,
            self.pieces.len(),
            self.perimeter_m(),
            self.x_ref_m
        )
    }
}

/// The radius deviation of an outline: a table linear in θ (periodic) plus a polygon A·cos(nθ).
pub(crate) struct Deviation<'a> {
    /// The table's angles in [0, 2π), strictly increasing, and its Δr (m); empty for none.
    pub angles: &'a [f64],
    /// Δr at those angles (m).
    pub values: &'a [f64],
    /// n, the polygon's order (0 for none).
    pub order: u32,
    /// A, its amplitude (m).
    pub amplitude_m: f64,
}

impl Outline {
    /// The outline R + Δr and its rolling geometry, with θ0 = `start_rad` at the bottom at the
    /// reference time.
    pub(crate) fn new(radius_m: f64, deviation: &Deviation, start_rad: f64) -> Outline {
        let (theta, rho, run) = densify(radius_m, deviation);
        let hull = hull(&theta, &rho);
        let n = theta.len();
        let m = hull.len();
        // Unwrapped angles of the hull's vertices, from the first one.
        let mut unwrapped = Vec::with_capacity(m + 1);
        for (k, &v) in hull.iter().enumerate() {
            let mut a = theta[v];
            if k > 0 {
                while a < unwrapped[k - 1] {
                    a += 2.0 * PI;
                }
            }
            unwrapped.push(a);
        }
        unwrapped.push(unwrapped[0] + 2.0 * PI);
        let point = |v: usize| (rho[v] * theta[v].cos(), rho[v] * theta[v].sin());
        // Each edge k (vertex k to k + 1): an arc (its β range is its angles) or straight (one β,
        // its outward normal).
        let edges: Vec<Option<f64>> = (0..m)
            .map(|k| {
                let (a, b) = (hull[k], hull[(k + 1) % m]);
                let steps = (b + n - a) % n;
                let on_arc = steps >= 1 && run[a] != usize::MAX && (a..a + steps).all(|j| run[j % n] == run[a]);
                if on_arc {
                    None
                } else {
                    let (pa, pb) = (point(a), point(b));
                    let (ex, ey) = (pb.0 - pa.0, pb.1 - pa.1);
                    let mut normal = (-ex).atan2(ey);
                    let mid = 0.5 * (unwrapped[k] + unwrapped[k + 1]);
                    normal += 2.0 * PI * ((mid - normal) / (2.0 * PI)).round();
                    Some(normal)
                }
            })
            .collect();
        // Where each edge's support begins and ends.
        let begins = |k: usize| edges[k].unwrap_or(unwrapped[k]);
        let ends = |k: usize| edges[k].unwrap_or(unwrapped[k + 1]);
        let mut pieces = Vec::with_capacity(2 * m);
        let mut b = ends(m - 1) - 2.0 * PI;
        for k in 0..m {
            let r = rho[hull[k]];
            let start = begins(k).max(b);
            if start > b {
                pieces.push(Piece { r, theta: unwrapped[k], b0: b, arc: false });
            }
            b = start;
            if edges[k].is_none() {
                pieces.push(Piece { r, theta: f64::NAN, b0: b, arc: true });
                b = ends(k).max(b);
            }
        }
        let b_end = ends(m - 1).max(b);
        let piece_end = |i: usize| if i + 1 < pieces.len() { pieces[i + 1].b0 } else { b_end };
        let mut x_start = Vec::with_capacity(pieces.len() + 1);
        let mut x = 0.0;
        let mut busy: Vec<(f64, f64)> = Vec::new();
        let mut min_h = f64::INFINITY;
        for (i, p) in pieces.iter().enumerate() {
            x_start.push(x);
            let (b0, b1) = (p.b0, piece_end(i));
            let dx = if p.arc { p.r * (b1 - b0) } else { p.r * ((b1 - p.theta).sin() - (b0 - p.theta).sin()) };
            let h_ends = if p.arc { p.r } else { p.r * (b0 - p.theta).cos().min((b1 - p.theta).cos()) };
            min_h = min_h.min(h_ends);
            if !(p.arc && p.r == radius_m) && dx > 0.0 {
                match busy.last_mut() {
                    Some(last) if last.1 >= x => last.1 = x + dx,
                    _ => busy.push((x, x + dx)),
                }
            }
            x += dx;
        }
        x_start.push(x);
        let mut outline = Outline { radius_m, pieces, x_start, x_ref_m: 0.0, busy, max_drop_m: radius_m - min_h };
        outline.x_ref_m = outline.x_at_beta(start_rad);
        outline
    }

    /// The rolled length of one turn: the centre's travel while the wheel turns once (m), the
    /// perimeter of the outline's convex hull (2πR for a round wheel).
    pub fn perimeter_m(&self) -> f64 {
        *self.x_start.last().expect("at least one piece")
    }

    /// The largest drop R − H over a turn (m).
    pub fn max_drop_m(&self) -> f64 {
        self.max_drop_m
    }

    /// The centre's travel X from the start of the pieces to where β points down.
    fn x_at_beta(&self, beta: f64) -> f64 {
        let b_begin = self.pieces[0].b0;
        let turns = ((beta - b_begin) / (2.0 * PI)).floor();
        let beta = beta - turns * 2.0 * PI;
        let i = self.pieces.partition_point(|p| p.b0 <= beta).max(1) - 1;
        let p = self.pieces[i];
        let dx = if p.arc { p.r * (beta - p.b0) } else { p.r * ((beta - p.theta).sin() - (p.b0 - p.theta).sin()) };
        self.x_start[i] + dx
    }

    /// H, the centre's height above the rail, when the direction `beta` (rad) points down: the
    /// support function of the outline (m).
    pub fn height_at_angle(&self, beta: f64) -> f64 {
        self.height_at_travel(self.x_at_beta(beta))
    }

    /// H when the centre has travelled X (m) from the start of the pieces (periodic).
    fn height_at_travel(&self, x: f64) -> f64 {
        let period = self.perimeter_m();
        let x = x - period * (x / period).floor();
        let i = self.x_start[..self.pieces.len()].partition_point(|&s| s <= x).max(1) - 1;
        let p = self.pieces[i];
        if p.arc {
            return p.r;
        }
        let u = ((p.b0 - p.theta).sin() + (x - self.x_start[i]) / p.r).clamp(-1.0, 1.0);
        p.r * ((1.0 - u) * (1.0 + u)).sqrt()
    }

    /// The drop z_r = R − H (m) when the centre is `s_m` (m) past where it was with θ0 at the
    /// bottom (negative before).
    pub fn drop_at_travel(&self, s_m: f64) -> f64 {
        self.radius_m - self.height_at_travel(self.x_ref_m + s_m)
    }

    /// Whether the drop is exactly 0 for every centre position in [`s0_m`, `s1_m`].
    pub fn round_between(&self, s0_m: f64, s1_m: f64) -> bool {
        if self.busy.is_empty() {
            return true;
        }
        let period = self.perimeter_m();
        let (x0, x1) = (self.x_ref_m + s0_m, self.x_ref_m + s1_m);
        if x1 - x0 >= period {
            return false;
        }
        let shift = period * (x0 / period).floor();
        let (x0, x1) = (x0 - shift, x1 - shift);
        // A margin of a nanometre against rounding at the ends of the round parts.
        let eps = 1e-9;
        !self
            .busy
            .iter()
            .any(|&(a, b)| (b + eps >= x0 && a - eps <= x1) || (b + period + eps >= x0 && a + period - eps <= x1))
    }
}

/// The outline densified: angles in [0, 2π) increasing, radii, and for each edge (point j to
/// j + 1, the last to the first) the id of the run of constant radius it lies on (usize::MAX if
/// the radius varies along it).
fn densify(radius_m: f64, d: &Deviation) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let (angles, values): (Vec<f64>, Vec<f64>) =
        if d.angles.is_empty() { (vec![0.0], vec![0.0]) } else { (d.angles.to_vec(), d.values.to_vec()) };
    let polygon = d.order > 0 && d.amplitude_m != 0.0;
    let step = if polygon { MAX_STEP_RAD.min(0.05 / d.order as f64) } else { MAX_STEP_RAD };
    let n_table = angles.len();
    let mut theta = Vec::new();
    let mut rho = Vec::new();
    let mut flat = Vec::new();
    for i in 0..n_table {
        let (a0, v0) = (angles[i], values[i]);
        let (a1, v1) = if i + 1 < n_table { (angles[i + 1], values[i + 1]) } else { (angles[0] + 2.0 * PI, values[0]) };
        let count = ((a1 - a0) / step).ceil().max(1.0) as usize;
        let constant = !polygon && v0 == v1;
        for j in 0..count {
            let f = j as f64 / count as f64;
            let a = a0 + f * (a1 - a0);
            let dr = if constant { v0 } else { v0 + f * (v1 - v0) };
            let dr = if polygon { dr + d.amplitude_m * (d.order as f64 * a).cos() } else { dr };
            theta.push(a);
            rho.push(radius_m + dr);
            flat.push(constant);
        }
    }
    // Runs: consecutive constant edges of the same radius share an id.
    let n = theta.len();
    let mut run = vec![usize::MAX; n];
    let mut id = 0;
    for j in 0..n {
        if flat[j] {
            let continues = j > 0 && flat[j - 1] && rho[j - 1] == rho[j];
            if !continues {
                id += 1;
            }
            run[j] = id;
        }
    }
    // The last run wraps onto the first when they are one arc.
    if n > 1 && flat[n - 1] && flat[0] && rho[n - 1] == rho[0] && run[0] != run[n - 1] {
        let (first, last) = (run[0], run[n - 1]);
        for r in run.iter_mut().filter(|r| **r == last) {
            *r = first;
        }
    }
    (theta, rho, run)
}

/// The convex hull's vertices (indices, counter-clockwise from the farthest point) of the points
/// ρ_j(cos θ_j, sin θ_j), sorted by angle around the centre, which the hull contains (a Graham
/// scan from a vertex known to be on it).
fn hull(theta: &[f64], rho: &[f64]) -> Vec<usize> {
    let n = theta.len();
    let p: Vec<(f64, f64)> = (0..n).map(|j| (rho[j] * theta[j].cos(), rho[j] * theta[j].sin())).collect();
    let first = (0..n).max_by(|&a, &b| rho[a].total_cmp(&rho[b])).expect("points");
    let cross = |o: usize, a: usize, b: usize| {
        let (ax, ay) = (p[a].0 - p[o].0, p[a].1 - p[o].1);
        let (bx, by) = (p[b].0 - p[o].0, p[b].1 - p[o].1);
        ax * by - ay * bx
    };
    let mut stack: Vec<usize> = Vec::with_capacity(n);
    for k in 0..=n {
        let j = (first + k) % n;
        while stack.len() >= 2 && cross(stack[stack.len() - 2], stack[stack.len() - 1], j) <= 0.0 {
            stack.pop();
        }
        if k < n {
            stack.push(j);
        }
    }
    stack
}
