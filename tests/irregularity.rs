//! The irregularity parameters through the binary, as a user meets them: a wheel profile named
//! relative to the case file, a missing file refused by name, and rail roughness swept over seeds
//! with the same bytes at 1 and 2 threads.

mod common;

use common::{ok, s, wheelflat};
use wheelflat_sweep::table::read_parquet;

#[test]
fn simulate_reads_a_wheel_profile_beside_the_case_and_records_the_rail_height() {
    let dir = tempfile::tempdir().unwrap();
    let profiles = dir.path().join("profiles");
    std::fs::create_dir(&profiles).unwrap();
    std::fs::copy(
        common::reference().join("irregularity/profiles/wheel_chord_flat_72mm.csv"),
        profiles.join("chord.csv"),
    )
    .unwrap();
    let case = dir.path().join("chord.json");
    std::fs::write(
        &case,
        r#"{"speed_m_s": 20, "flat_shape": "profile", "wheel_profile_file": "profiles/chord.csv", "flat_passages": 4,
           "rail_dip_length_m": 0.5, "rail_dip_depth_m": 0.0001, "rail_dip_position_m": 3}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let text = ok(&["simulate", &s(&case), "--out", &s(&out), "--json"]);
    let summary: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    // The chord profile at 20 m/s: the reference's peak is 326.5 kN (irregularity.csv); the shallow
    // dip far from the flat's steady passages leaves it.
    let peak = summary["peak_force_n"].as_f64().unwrap();
    assert!((peak / 326_503.9 - 1.0).abs() < 0.02, "peak {peak}");
    assert_eq!(summary["case"]["wheel_profile_file"], "profiles/chord.csv", "{summary}");
    assert!(summary["roughness_shortest_wavelength_m"].is_null());
    let (history, _) = read_parquet(&out.join("history.parquet")).unwrap();
    let (t, eta) = (history.f64s("t_s").unwrap(), history.f64s("rail_height_m").unwrap());
    // At x = 3.25 m, mid-dip, the rail is 0.1 mm low.
    let i = t.iter().position(|&t| t >= 3.25 / 20.0).unwrap();
    assert!((eta[i] + 1e-4).abs() < 1e-8, "{}", eta[i]);
    assert_eq!(eta[10], 0.0);
}

#[test]
fn a_missing_profile_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case.json");
    std::fs::write(&case, r#"{"flat_shape": "profile", "wheel_profile_file": "nowhere.csv"}"#).unwrap();
    let out = wheelflat(&["simulate", &s(&case), "--out", &s(&dir.path().join("out"))]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("parameter `wheel_profile_file`: file `nowhere.csv`: cannot read"), "{err}");
    assert!(err.contains(&s(&dir.path().join("nowhere.csv"))), "{err}");
}

#[test]
fn roughness_seeds_sweep_to_the_same_bytes_at_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("seeds.json");
    std::fs::write(
        &study,
        r#"{"name": "seeds", "base": {"flat_shape": "none", "rail_roughness": "iso3095", "rail_roughness_offset_db": 10, "duration_s": 0.25},
            "grid": {"speed_m_s": [20, 40], "roughness_seed": [1, 2]}}"#,
    )
    .unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    ok(&["sweep", &s(&study), "--out", &s(&one), "--threads", "1", "--quiet"]);
    ok(&["sweep", &s(&study), "--out", &s(&two), "--threads", "2", "--quiet"]);
    let bytes = |d: &std::path::Path| std::fs::read(d.join("peaks.parquet")).unwrap();
    assert_eq!(bytes(&one), bytes(&two));
    let (t, _) = read_parquet(&one.join("peaks.parquet")).unwrap();
    let (seed, max) = (t.f64s("roughness_seed").unwrap(), t.f64s("max_force_n").unwrap());
    assert_eq!(seed, &[1.0, 2.0, 1.0, 2.0]);
    assert!((max[0] - max[1]).abs() > 100.0 && (max[2] - max[3]).abs() > 100.0, "{max:?}");
    assert_eq!(t.strs("rail_roughness").unwrap()[0], "iso3095");
    let kept = t.f64s("roughness_shortest_wavelength_m").unwrap();
    // At 40 m/s the time step's Nyquist frequency, 12.5 kHz, is the limit (f_max is 20 kHz there,
    // automatically): wavelengths from 3.2 mm up are kept.
    assert!(kept[0] < 0.00283 && (0.0032..0.00321).contains(&kept[2]), "{kept:?}");
}

/// studies/roughness.json's first five seeds (both offsets, every speed: 80 points) by both
/// methods: the literal and the fast method agree within 1e-4 at every point, in the peak force
/// and in the other force fields and the bending moment. (The whole study's other 45 seeds are
/// the same computation with other phases; five keep the test to some 30 s on 2 shared cores.)
#[test]
fn the_literal_and_fast_methods_agree_on_the_roughness_studys_first_five_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::study("roughness.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["grid"]["roughness_seed"] = serde_json::json!({"start": 0, "stop": 4, "step": 1});
    json["grid"]["solver_method"] = serde_json::json!(["fast", "literal"]);
    let study = dir.path().join("roughness5.json");
    std::fs::write(&study, json.to_string()).unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert_eq!(t.rows(), 160);
    assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
    let method = t.strs("solver_method").unwrap();
    let mut worst = 0.0_f64;
    for field in ["peak_force_n", "first_impact_peak_n", "max_force_n", "min_force_n", "peak_bending_moment_nm"] {
        let v = t.f64s(field).unwrap();
        // solver_method is the last axis: fast, literal alternate.
        for r in (0..160).step_by(2) {
            assert_eq!((method[r].as_str(), method[r + 1].as_str()), ("fast", "literal"));
            // A minimum near 0 (loss of contact) relative to P0.
            let scale = if field == "min_force_n" { v[r + 1].abs().max(100e3) } else { v[r + 1].abs() };
            let d = (v[r] - v[r + 1]).abs() / scale;
            assert!(d < 1e-4, "row {r}: {field} fast {} literal {} ({d:e})", v[r], v[r + 1]);
            worst = worst.max(d);
        }
    }
    println!("worst relative difference over 80 points: {worst:e}");
}
