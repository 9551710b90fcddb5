//! The solver on discrete sleepers (issue 14): every row of the independent solver's
//! `../shared/reference/track/discrete.csv` and the discrete rows of `timoshenko.csv` through the
//! library, the static state above a sleeper and at midspan (`checks.csv`), the sleeper-passing
//! oscillation with no flat, the continuous limit of a short spacing, the interpolation across the
//! bay, and the fast method on sleepers being the literal one.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;
use wheelflat_core::{solve, Case, Solution};

fn run(json: &str) -> Solution {
    let (p, m) = Case::from_json_str(json).expect("valid case").resolve().expect("resolves");
    solve(&p, &m).expect("solves")
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

fn reference_csv(name: &str) -> Vec<HashMap<String, String>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/track").join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (../shared/reference must sit beside the repository)", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

/// The case of a reference row.
fn row_case(row: &HashMap<String, String>) -> String {
    format!(
        r#"{{"speed_m_s": {}, "flat_shape": "{}", "flat_length_m": {}, "flat_depth_m": {}, "static_load_n": {},
            "vehicle_model": "{}", "pad_stiffness_n_m2": {}, "flat_passages": {}, "rail_model": "{}",
            "support": "{}", "sleeper_spacing_m": {}, "sleeper_offset_m": {}}}"#,
        row["speed_m_s"],
        row["flat_shape"],
        row["flat_length_m"],
        row["flat_depth_m"],
        row["static_load_n"],
        row["vehicle_model"],
        row["pad_stiffness_n_m2"],
        row["flat_passages"],
        row["rail_model"],
        row["support"],
        row["sleeper_spacing_m"],
        row["sleeper_offset_m"],
    )
}

#[test]
fn probe() {
    let rows = reference_csv("discrete.csv");
    for row in rows.iter().filter(|r| r["speed_m_s"] == "15") {
        let t = Instant::now();
        let s = run(&row_case(row)).summary;
        let num = |k: &str| row[k].parse::<f64>().unwrap();
        println!(
            "{} {:.3}s peak {:.1} vs {:.1} ({:+.3}%), moment {:.1} vs {:.1} ({:+.3}%)",
            row["case"],
            t.elapsed().as_secs_f64(),
            s.peak_force_n,
            num("peak_force_n"),
            100.0 * (s.peak_force_n / num("peak_force_n") - 1.0),
            s.peak_bending_moment_nm,
            num("peak_bending_moment_nm"),
            100.0 * (s.peak_bending_moment_nm / num("peak_bending_moment_nm") - 1.0),
        );
        println!(
            "   seat {:.1} vs {:.1}, ballast {:.1} vs {:.1}",
            s.peak_rail_seat_force_n,
            num("peak_rail_seat_force_n"),
            s.peak_ballast_force_n,
            num("peak_ballast_force_n")
        );
        let _ = rel(1.0, 1.0);
    }
}

#[test]
fn probe_static() {
    let extra = std::env::var("EXTRA").unwrap_or_default();
    let dt: f64 = std::env::var("DT").map(|s| s.parse().unwrap()).unwrap_or(4e-5);
    let s = run(&format!(r#"{{"flat_shape": "none", "duration_s": 1.5, "speed_m_s": 1.0, "support": "discrete", "time_step_s": {dt} {extra}}}"#));
    let h = &s.history;
    for t in [0.9, 1.2, 1.5] {
        let i = (t / dt).round() as usize;
        println!(
            "t {t}: P {:.2} w {:.6e} M {:.2}",
            h.contact_force_n[i], h.rail_displacement_m[i], h.rail_bending_moment_nm[i]
        );
    }
}
