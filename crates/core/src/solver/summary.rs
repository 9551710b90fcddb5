//! The summary of docs/model.md from a run's contact force, Hertz deflection and track loads.

use super::loads::AllLoads;
use crate::problem::Problem;
use crate::solution::{longest_loss, refined_extreme, weld_peaks, Summary, Windows};

/// The summary of docs/model.md from the contact force, the Hertz deflection and the track loads at
/// t = i·Δt.
///
/// `contact_at_zero_m` is the contact's position at t = 0 (0 for the one wheel, −a for a bogie's
/// trailing wheel): when it meets a dipped weld, for P1 and P2.
pub(crate) fn summarize(
    problem: &Problem,
    dt: f64,
    p: &[f64],
    delta: &[f64],
    all: &AllLoads,
    w: Windows,
    contact_at_zero_m: f64,
) -> Summary {
    let (loads, sleepers) = (&all.at_contact, all.sleepers.as_ref());
    // A load not computed is NaN, without a scan.
    let steady_peak = |y: Option<&Vec<f64>>| y.map_or(f64::NAN, |y| refined_extreme(dt, y, w.steady.clone(), 1.0).0);
    let peak_bending_moment_nm = steady_peak(loads.moment.as_ref());
    let peak_pad_force_n_m = steady_peak(loads.pad.as_ref());
    let peak_ballast_force_n_m = steady_peak(loads.ballast.as_ref());
    let peak_rail_seat_force_n = steady_peak(sleepers.map(|s| &s.rail_seat));
    let peak_ballast_force_n = steady_peak(sleepers.map(|s| &s.ballast));
    let (peak_force_n, time_of_peak_s) = refined_extreme(dt, p, w.steady.clone(), 1.0);
    let (first_impact_peak_n, _) = refined_extreme(dt, p, w.first.clone(), 1.0);
    let (max_force_n, _) = refined_extreme(dt, p, w.from_flat.clone(), 1.0);
    let (min_force_n, _) = refined_extreme(dt, p, w.steady.clone(), -1.0);
    let loss_of_contact_s = longest_loss(dt, p, delta, w.steady);
    let ((p1_force_n, p1_time_s), (p2_force_n, p2_time_s)) =
        problem.excitation.rail().dip().map_or(((f64::NAN, f64::NAN), (f64::NAN, f64::NAN)), |d| {
            let v = problem.speed_m_s;
            let enter_s = (d.position_m - contact_at_zero_m) / v;
            weld_peaks(dt, p, enter_s, enter_s + d.length_m / v)
        });
    Summary {
        peak_force_n,
        time_of_peak_s,
        first_impact_peak_n,
        max_force_n,
        min_force_n,
        loss_of_contact_s,
        flat_passages: w.passages,
        peak_bending_moment_nm,
        peak_pad_force_n_m,
        peak_ballast_force_n_m,
        dynamic_factor: peak_force_n / problem.vehicle.static_load_n,
        peak_rail_seat_force_n,
        peak_ballast_force_n,
        // A bogie's run sets these from its other wheel.
        other_wheel_peak_force_n: f64::NAN,
        other_wheel_min_force_n: f64::NAN,
        roughness_shortest_wavelength_m: problem
            .excitation
            .rail()
            .roughness()
            .map_or(f64::NAN, |r| r.shortest_wavelength_m()),
        p1_force_n,
        p1_time_s,
        p2_force_n,
        p2_time_s,
    }
}
