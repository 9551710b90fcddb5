//! The paper's numbers (docs/model.md), reproduced by the binary on the bundled case files, with the
//! defaults of docs/model.md. Nothing is tuned: the case files hold only speed and flat.

mod common;
use common::*;
use wheelflat_sweep::table::read_parquet;

#[test]
fn paper_15ms_72mm_case() {
    let dir = tempfile::tempdir().unwrap();
    let s = simulate_json("paper-15ms-72mm.json", dir.path());
    let f = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
    assert!(rel(f("peak_force_n"), 166.14e3) < 0.01, "peak {}", f("peak_force_n"));
    assert!(rel(f("first_impact_peak_n"), 166.55e3) < 0.01, "first impact {}", f("first_impact_peak_n"));
    assert!(rel(f("min_force_n"), 18.46e3) < 0.03, "min {}", f("min_force_n"));
    assert_eq!(s["flat_passages"], 8);
    // The summary echoes the full case with defaults filled in.
    assert_eq!(s["case"]["body_mass_kg"], 9250.0);
    assert_eq!(s["case"]["hertz_constant_n_m1_5"], 8.4318e10);
    assert_eq!(s["case"]["solver_method"], "fast");
    // The files, and the same summary in summary.json.
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(saved, s);
    let (h, _) = read_parquet(&dir.path().join("history.parquet")).unwrap();
    for c in
        ["t_s", "contact_force_n", "wheel_displacement_m", "body_displacement_m", "rail_displacement_m", "flat_drop_m"]
    {
        assert_eq!(h.f64s(c).unwrap_or_else(|| panic!("column {c}")).len(), 37501, "{c}");
    }
    // The history's largest sample is the summary's refined maximum, less at most the refinement.
    let p = h.f64s("contact_force_n").unwrap();
    let sampled = p.iter().cloned().fold(0.0, f64::max);
    assert!(
        sampled <= f("max_force_n") && sampled > f("max_force_n") * (1.0 - 1e-3),
        "{sampled} vs {}",
        f("max_force_n")
    );
    assert!(dir.path().join("history.svg").exists());
}

/// `peak_tol`: the relative tolerance on the peak, about 10 times what is measured against its
/// source (docs/model.md, "The paper's numbers, reproduced").
fn check_fig6(file: &str, peak_n: f64, peak_tol: f64, loss_s: f64) {
    let dir = tempfile::tempdir().unwrap();
    let s = simulate_json(file, dir.path());
    let (peak, loss) = (s["peak_force_n"].as_f64().unwrap(), s["loss_of_contact_s"].as_f64().unwrap());
    assert!(rel(peak, peak_n) < peak_tol, "{file}: peak {peak} vs {peak_n}");
    assert!((loss - loss_s).abs() < 2e-4, "{file}: loss of contact {loss} vs {loss_s}");
}

#[test]
fn fig6_at_20ms_matches_the_paper() {
    // Against the paper's figure, read off a plot: measured 0.50% and 0.40%.
    check_fig6("paper-fig6-20ms-120mm-1.2mm.json", 216.7e3, 0.02, 2.03e-3);
    check_fig6("paper-fig6-20ms-120mm-1.6mm.json", 261.0e3, 0.02, 2.73e-3);
}

#[test]
fn fig6_flats_at_15ms_match_the_independent_solver() {
    // Against the independent solver: measured 0.06% and 0.05%.
    check_fig6("paper-fig6-15ms-120mm-1.2mm.json", 242.6e3, 0.005, 1.06e-3);
    check_fig6("paper-fig6-15ms-120mm-1.6mm.json", 269.1e3, 0.005, 2.96e-3);
}

#[test]
fn green_command_writes_fig3() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(&["green", &study("paper-15ms-72mm.json"), "--out", &s(dir.path())]);
    assert!(out.contains("µm/(N·s)"), "{out}");
    let (t, _) = read_parquet(&dir.path().join("green.parquet")).unwrap();
    let (ts, g) = (t.f64s("t_s").unwrap(), t.f64s("green_m_n_s").unwrap());
    let peak = g.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    assert!(rel(peak, 5.15e-6) < 0.01, "peak {peak}");
    let late = ts.iter().zip(g).filter(|(t, _)| **t > 0.06).fold(0.0_f64, |a, (_, x)| a.max(x.abs()));
    assert!(late < 1e-3 * peak);
    assert!(ts.last().unwrap() > &0.08);
}

#[test]
fn literal_method_reproduces_the_paper_case_too() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("literal.json");
    std::fs::write(&case, r#"{"speed_m_s": 15, "solver_method": "literal"}"#).unwrap();
    let text = ok(&["simulate", &s(&case), "--out", &s(&dir.path().join("out")), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(rel(v["peak_force_n"].as_f64().unwrap(), 166.14e3) < 0.01);
    assert_eq!(v["case"]["solver_method"], "literal");
}
