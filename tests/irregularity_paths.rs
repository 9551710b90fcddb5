//! The irregularity parameters through every path a study can take (issue 23's "done when"): every
//! track and vehicle model by both methods, a limit search over a weld's depth, a map of a weld's
//! P1, shards merged over a rail profile file and roughness seeds, statistics over seeds on the
//! discrete track. (Resume with a file parameter: tests/study_files.rs; resume and seeds at one
//! and two threads: tests/resume.rs, tests/irregularity.rs.)

mod common;
use common::*;
use wheelflat_sweep::table::read_parquet;

/// The short weld (50 mm × 0.2 mm at 5 m) on an ISO 3095 rail (seed 3) at 30 m/s on the
/// continuous Euler track, on discrete sleepers, on the Timoshenko rail and under the bogie (on
/// both supports), by
/// both methods: every run is ok, the methods agree within 1e-4 in P1, P2 and the largest force,
/// and P1 is 157.9 kN on the continuous Euler track, 155.9 kN on sleepers (the weld 0.2 m past a
/// sleeper), 148.8 kN on the Timoshenko rail (shear lowers the rail's local stiffness) and
/// 157.2 kN under the bogie's leading wheel (its trailing wheel 3 m behind; 157.5 kN by the product
/// rule the bogie ran by before engine 0.4.0's corrected quadrature reached it), 155.7 kN under the
/// bogie on sleepers, each within 1.7 ms of the wheel reaching the weld.
#[test]
fn every_track_and_vehicle_model_takes_a_weld_on_a_rough_rail_by_both_methods() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("models.json");
    std::fs::write(
        &study,
        r#"{"name": "models", "base": {"flat_shape": "none", "rail_dip_length_m": 0.05, "rail_dip_depth_m": 0.0002,
              "rail_dip_position_m": 5, "rail_roughness": "iso3095", "roughness_seed": 3, "speed_m_s": 30, "duration_s": 0.2},
            "grid": {"solver_method": ["fast", "literal"]},
            "zip": [{"support": ["continuous", "discrete", "continuous", "continuous", "discrete"],
                     "rail_model": ["euler", "euler", "timoshenko", "euler", "euler"],
                     "vehicle_model": ["vehicle", "vehicle", "vehicle", "bogie", "bogie"]}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
    let (p1, p1_t) = (t.f64s("p1_force_n").unwrap(), t.f64s("p1_time_s").unwrap());
    for field in ["p1_force_n", "p2_force_n", "max_force_n"] {
        let v = t.f64s(field).unwrap();
        for r in 0..5 {
            assert!(rel(v[r], v[r + 5]) < 1e-4, "{field}, model {r}: fast {} literal {}", v[r], v[r + 5]);
        }
    }
    for (r, want) in [157.87e3, 155.88e3, 148.84e3, 157.17e3, 155.68e3].into_iter().enumerate() {
        assert!((p1[r] - want).abs() < 200.0, "model {r}: P1 = {}", p1[r]);
        let after = p1_t[r] - 5.0 / 30.0;
        assert!(after > 0.0 && after < 1.7e-3, "model {r}: {after}");
    }
}

/// A limit search over an irregularity parameter: the weld depth at which P1 first exceeds
/// 200 kN, for the 50 mm weld: 0.540 mm at 20 m/s, 0.216 mm at 40 m/s (P1 − P0 nearly
/// proportional to the depth, and 2.5 times the gain per depth at twice the speed). The run at the
/// limit value stays at or under 200 kN; the run at the value that exceeded goes over.
#[test]
fn a_limit_search_finds_the_weld_depth_of_a_p1() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("limit.json");
    std::fs::write(
        &study,
        r#"{"name": "wlimit", "base": {"flat_shape": "none", "rail_dip_length_m": 0.05, "rail_dip_position_m": 5, "duration_s": 0.3},
            "grid": {"speed_m_s": [20, 40]},
            "limit": {"parameter": "rail_dip_depth_m", "from": 0.00005, "to": 0.001, "resolution": 0.00005,
                      "tolerance": 0.000001, "field": "p1_force_n", "threshold": 200000}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (t, _) = read_parquet(&out.join("limits.parquet")).unwrap();
    let (limit, exceeded) = (t.f64s("limit_value").unwrap(), t.f64s("exceeded_value").unwrap());
    assert!((limit[0] - 0.540e-3).abs() < 2e-6 && (limit[1] - 0.2164e-3).abs() < 2e-6, "{limit:?}");
    for (r, speed) in [20.0, 40.0].into_iter().enumerate() {
        let p1 = |depth: f64| {
            let json = format!(
                r#"{{"flat_shape": "none", "rail_dip_length_m": 0.05, "rail_dip_position_m": 5, "duration_s": 0.3,
                     "speed_m_s": {speed}, "rail_dip_depth_m": {depth}}}"#
            );
            let (p, m) = wheelflat_core::Case::from_json_str(&json).unwrap().resolve().unwrap();
            wheelflat_core::solve(&p, &m).unwrap().summary.p1_force_n
        };
        assert!(p1(limit[r]) <= 200e3 && p1(exceeded[r]) > 200e3);
    }
}

/// A map of P1 over speed × weld depth: map.svg is drawn, with the P1 field named, and the P1 of
/// every point is finite and grows with the depth at each speed.
#[test]
fn a_map_of_a_welds_p1() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("map.json");
    std::fs::write(
        &study,
        r#"{"name": "wmap", "base": {"flat_shape": "none", "rail_dip_length_m": 0.05, "rail_dip_position_m": 5, "duration_s": 0.3},
            "grid": {"speed_m_s": [20, 30, 40], "rail_dip_depth_m": [0.0001, 0.0002, 0.0003]},
            "map": {"field": "p1_force_n"}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    assert!(svg.contains("p1 force"), "the map names its field");
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    let p1 = t.f64s("p1_force_n").unwrap();
    for speed in 0..3 {
        let row = &p1[3 * speed..3 * speed + 3];
        assert!(row[0] > 100e3 && row[1] > row[0] && row[2] > row[1], "{row:?}");
    }
    assert!(out.join("weld.svg").exists());
}

/// Shards over a rail profile file and roughness seeds merge into the bytes of the whole run (the
/// files' hashes travel with the shards into the merged output's metadata).
#[test]
fn shards_over_a_file_and_seeds_merge_to_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut table = String::from("x_m,rail_height_m\n");
    for i in 0..=20 {
        let u = 0.01 * i as f64;
        table += &format!("{},{:e}\n", 2.0 + u, -1.5e-4 * (1.0 - (2.0 * std::f64::consts::PI * u / 0.2).cos()));
    }
    std::fs::write(dir.path().join("weld.csv"), table).unwrap();
    let study = dir.path().join("sharded.json");
    std::fs::write(
        &study,
        r#"{"name": "sharded", "base": {"flat_shape": "none", "rail_profile_file": "weld.csv", "rail_roughness": "iso3095", "duration_s": 0.13},
            "grid": {"speed_m_s": [20, 40], "roughness_seed": {"start": 0, "stop": 19, "step": 1}}}"#,
    )
    .unwrap();
    let whole = dir.path().join("whole");
    ok(&["sweep", &s(&study), "--out", &s(&whole), "--quiet"]);
    let out = dir.path().join("sharded");
    for k in 0..2 {
        ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--shard", &format!("{k}/2")]);
    }
    ok(&["merge", &s(&out)]);
    let bytes = |d: &std::path::Path| std::fs::read(d.join("peaks.parquet")).unwrap();
    assert_eq!(bytes(&whole), bytes(&out), "the merged shards are the whole run");
    let (t, meta) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert!(meta.iter().any(|(k, v)| k == "wheelflat.files" && v.contains("weld.csv")));
    let max = t.f64s("max_force_n").unwrap();
    assert!(max[0] != max[1], "two seeds, two rails");
}

/// Statistics over roughness seeds on discrete sleepers: one row per speed, the count of seeds,
/// the median of three peaks is their middle one, and the sleepers' own peak fields are finite.
#[test]
fn statistics_over_seeds_on_the_discrete_track() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("stats.json");
    std::fs::write(
        &study,
        r#"{"name": "dstats", "base": {"support": "discrete", "rail_roughness": "iso3095", "rail_roughness_offset_db": 10, "flat_passages": 2},
            "grid": {"speed_m_s": [20, 30], "roughness_seed": [0, 1, 2]},
            "statistics": {"over": "roughness_seed", "fields": ["peak_force_n", "peak_rail_seat_force_n"], "quantiles": [0.5]}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (peaks, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    let (stats, _) = read_parquet(&out.join("statistics.parquet")).unwrap();
    assert_eq!(stats.rows(), 2);
    assert_eq!(stats.f64s("count").unwrap(), &[3.0, 3.0]);
    let p = peaks.f64s("peak_force_n").unwrap();
    for r in 0..2 {
        let mut three = p[3 * r..3 * r + 3].to_vec();
        three.sort_by(f64::total_cmp);
        assert_eq!(stats.f64s("peak_force_n_p50").unwrap()[r], three[1]);
        assert!(three[0] < three[2], "three rails, three peaks");
    }
    assert!(stats.f64s("peak_rail_seat_force_n_max").unwrap().iter().all(|v| v.is_finite() && *v > 0.0));
}
