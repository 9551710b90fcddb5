//! The Timoshenko rail through the binary: the independent solver's runs
//! (`tests/data/reference/track/timoshenko.csv`), the bundled `track-models` study by both methods,
//! shards, and the Green's function that `green` writes.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

#[test]
fn every_continuous_timoshenko_reference_run_through_simulate() {
    let reference = reference().join("track").join("timoshenko.csv");
    let rows: Vec<_> = read_csv(&reference)
        .into_iter()
        .filter(|r| r["support"] == "continuous" && r["flat_shape"] != "none")
        .collect();
    assert_eq!(rows.len(), 10, "the paper case, four Fig. 6 flats and five speeds");
    let dir = tempfile::tempdir().unwrap();
    // (field, tolerance): the contact force within 2%, the track loads within 3% (issue 13).
    let fields = [
        ("peak_force_n", 0.02),
        ("peak_bending_moment_nm", 0.03),
        ("peak_pad_force_n_m", 0.03),
        ("peak_ballast_force_n_m", 0.03),
    ];
    let mut worst = vec![(0.0_f64, String::new()); fields.len()];
    for r in &rows {
        let num = |k: &str| r[k].parse::<f64>().unwrap();
        let case = serde_json::json!({
            "rail_model": r["rail_model"], "speed_m_s": num("speed_m_s"), "flat_shape": r["flat_shape"],
            "flat_length_m": num("flat_length_m"), "flat_depth_m": num("flat_depth_m"),
            "static_load_n": num("static_load_n"), "vehicle_model": r["vehicle_model"],
            "pad_stiffness_n_m2": num("pad_stiffness_n_m2"), "flat_passages": num("flat_passages"),
        });
        let file = dir.path().join(format!("{}.json", r["case"]));
        std::fs::write(&file, case.to_string()).unwrap();
        let text = ok(&["simulate", &s(&file), "--out", &s(&dir.path().join(&r["case"])), "--json"]);
        let summary: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        for ((field, _), w) in fields.iter().zip(worst.iter_mut()) {
            let d = rel(summary[*field].as_f64().unwrap(), num(field));
            println!("{}: {field} {:.3}% from the reference", r["case"], 100.0 * d);
            if !(d <= w.0) {
                *w = (d, r["case"].clone());
            }
        }
    }
    for ((field, tolerance), (d, case)) in fields.iter().zip(&worst) {
        println!("largest difference in {field}: {:.3}% ({case})", 100.0 * d);
        // Measured: 0.80% (contact force, 40 m/s, where the reference's own Δt error is 0.27%),
        // 0.19% (moment), 1.105% (pad force, 40 m/s), 0.27% (ballast force).
        assert!(*d < *tolerance, "{field}: largest difference {:.3}% at {case}", 100.0 * d);
    }
}

fn sweep(study: &str, out: &Path) {
    ok(&["sweep", study, "--out", &s(out), "--quiet", "--threads", "2"]);
}

#[test]
fn track_models_study_by_both_methods_and_what_shear_does_to_the_impact() {
    let dir = tempfile::tempdir().unwrap();
    // The continuous rows only: on sleepers the fast method's FFT sums are the literal ones to
    // rounding and its sleeper forces within their fits' bound (crates/core/tests/discrete_solver.rs;
    // `sleeper-position` by both methods in tests/discrete.rs), and the test below runs them.
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study("track-models.json")).unwrap()).unwrap();
    json["grid"]["support"] = serde_json::json!(["continuous"]);
    let fast_file = dir.path().join("track-models-continuous.json");
    std::fs::write(&fast_file, json.to_string()).unwrap();
    sweep(&s(&fast_file), &dir.path().join("fast"));
    json["base"]["solver_method"] = "literal".into();
    let literal_file = dir.path().join("track-models-literal.json");
    std::fs::write(&literal_file, json.to_string()).unwrap();
    sweep(&s(&literal_file), &dir.path().join("literal"));
    let (fast, _) = read_parquet(&dir.path().join("fast/peaks.parquet")).unwrap();
    let (literal, _) = read_parquet(&dir.path().join("literal/peaks.parquet")).unwrap();
    for t in [&fast, &literal] {
        assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
    }
    let (a, b) = (fast.f64s("peak_force_n").unwrap(), literal.f64s("peak_force_n").unwrap());
    let model = fast.strs("rail_model").unwrap();
    let speed = fast.f64s("speed_m_s").unwrap();
    let worst = largest_rel(a, b);
    println!("track-models: largest fast/literal difference in peak_force_n {worst:.2e} over {} points", a.len());
    assert!(worst < 1e-4, "{worst}");
    // The shear-flexible rail lowers the impact, more at speed (reference: 166.4 -> 160.8 kN at
    // 15 m/s, 297.2 -> 247.9 kN at 40 m/s).
    let at = |m: &str, v: f64| (0..a.len()).find(|&r| model[r] == m && speed[r] == v).map(|r| a[r]).unwrap();
    for v in [15.0, 20.0, 30.0, 40.0] {
        assert!(at("timoshenko", v) < at("euler", v), "{v} m/s");
    }
    assert!(at("timoshenko", 40.0) / at("euler", 40.0) < 0.87);
    assert!(at("timoshenko", 15.0) / at("euler", 15.0) > 0.95);
}

#[test]
fn shards_of_a_timoshenko_study_merge_into_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("models.json");
    std::fs::write(
        &file,
        r#"{"name": "models", "description": "two rails", "base": {"flat_passages": 2},
            "grid": {"rail_model": ["euler", "timoshenko"], "speed_m_s": [10, 20, 30],
                     "rail_shear_coefficient": [0.34, 0.4]}}"#,
    )
    .unwrap();
    let single = dir.path().join("single");
    let line = ok(&["sweep", &s(&file), "--out", &s(&single), "--quiet"]);
    // Euler ignores the shear coefficient but the cache keys only what a rail model uses: one Euler
    // track and two Timoshenko tracks, each on two frequency grids (the automatic f_max is 20 kHz
    // at 30 m/s).
    assert!(line.contains(", 6 track Green's functions"), "{line}");
    let out = dir.path().join("sharded");
    for k in 0..2 {
        ok(&["sweep", &s(&file), "--out", &s(&out), "--quiet", "--shard", &format!("{k}/2")]);
    }
    ok(&["merge", &s(&out)]);
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), std::fs::read(single.join("peaks.parquet")).unwrap());
}

#[test]
fn green_of_a_timoshenko_track_integrates_to_its_static_compliance() {
    // ∫ g_w(0, 0, t) dt = G(0, ω = 0), the static compliance: 0.585267 mm per 100 kN for the
    // Timoshenko rail (checks.csv), 8.7% above the Euler rail's. The band-limited g_w rings
    // slightly before t = 0 (Gibbs), which `green` does not write: measured −0.59% at 10 kHz and
    // −0.29% at 20 kHz, so the area converges to the compliance as f_max grows.
    let dir = tempfile::tempdir().unwrap();
    let area = |extra: &str| {
        let file = dir.path().join("timoshenko.json");
        std::fs::write(&file, format!(r#"{{"rail_model": "timoshenko" {extra}}}"#)).unwrap();
        ok(&["green", &s(&file), "--out", &s(dir.path())]);
        let (t, _) = read_parquet(&dir.path().join("green.parquet")).unwrap();
        let (time, g) = (t.f64s("t_s").unwrap(), t.f64s("green_m_n_s").unwrap());
        (1..g.len()).map(|i| 0.5 * (g[i] + g[i - 1]) * (time[i] - time[i - 1])).sum::<f64>()
    };
    let compliance = 0.585267e-3 / 1e5;
    let (coarse, fine) = (area(""), area(r#", "green_max_frequency_hz": 20000, "time_step_s": 2e-5"#));
    assert!(rel(coarse, compliance) < 1e-2, "∫g dt = {coarse}");
    assert!(rel(fine, compliance) < 0.6 * rel(coarse, compliance), "∫g dt = {coarse} at 10 kHz, {fine} at 20 kHz");
}

/// The discrete half of `track-models.json` (both rails on sleepers, 1-40 m/s, sleeper 0 under the
/// wheel's start) as a user runs it: its rows at the reference's speeds (Euler at 5-40 m/s in
/// `discrete.csv`, Timoshenko at 15, 25 and 35 m/s in `timoshenko.csv`, both at offset 0) within
/// the issue's 3% of the independent solver; at walking pace the sleepers hardly matter (within
/// 0.5% of the continuous rows); and at 40 m/s they raise the impact on both rails.
#[test]
fn track_models_on_sleepers_against_the_reference_and_the_continuous_track() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("all");
    sweep(&study("track-models.json"), &out);
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
    let (peak, model, support, speed) = (
        t.f64s("peak_force_n").unwrap(),
        t.strs("rail_model").unwrap(),
        t.strs("support").unwrap(),
        t.f64s("speed_m_s").unwrap(),
    );
    assert_eq!(peak.len(), 316);
    let at = |m: &str, sup: &str, v: f64| {
        (0..peak.len()).find(|&r| model[r] == m && support[r] == sup && speed[r] == v).map(|r| peak[r]).unwrap()
    };
    let track = reference().join("track");
    let mut worst = (0.0_f64, String::new());
    let mut compared = 0;
    for file in ["discrete.csv", "timoshenko.csv"] {
        for r in read_csv(&track.join(file)) {
            let same = r["support"] == "discrete" && r["sleeper_offset_m"] == "0" && r["flat_shape"] == "rounded";
            if !same || r["flat_length_m"] != "0.072" || r["flat_passages"] != "4" {
                continue;
            }
            let v: f64 = r["speed_m_s"].parse().unwrap();
            let d = rel(at(&r["rail_model"], "discrete", v), r["peak_force_n"].parse().unwrap());
            println!("{file} {}: peak_force_n {:.3}% from the reference", r["case"], 100.0 * d);
            compared += 1;
            if !(d <= worst.0) {
                worst = (d, r["case"].clone());
            }
        }
    }
    assert_eq!(compared, 11, "8 Euler speeds and 3 Timoshenko ones");
    println!("track-models on sleepers: largest difference from the reference {:.3}% ({})", 100.0 * worst.0, worst.1);
    // Measured 0.136% (Euler, 25 m/s); the issue allows 3%, this asserts about 10 times the measured.
    assert!(worst.0 < 0.015, "{worst:?}");
    // At walking pace the sleepers are a physical bound, not an error: measured +0.016%, +0.052%,
    // −0.007% (Euler, 1, 2, 5 m/s) and +0.046%, +0.37%, −0.22% (Timoshenko).
    for m in ["euler", "timoshenko"] {
        for v in [1.0, 2.0, 5.0] {
            let (d, c) = (at(m, "discrete", v), at(m, "continuous", v));
            assert!(rel(d, c) < 5e-3, "{m} at {v} m/s: {d} on sleepers, {c} continuous");
        }
        assert!(at(m, "discrete", 40.0) > 1.03 * at(m, "continuous", 40.0), "{m} at 40 m/s");
    }
}
