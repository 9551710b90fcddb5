//! The bogie through every path a study takes, on every track model (both rails, continuous and
//! on sleepers) where the path depends on it: a sweep's rows are `simulate`'s summaries bit for
//! bit (the cache keeps the bogie's plans apart from the one-wheel vehicle's and from other axle
//! spacings), a limit search brackets its threshold with `simulate`, a map draws a bogie sweep,
//! shards merge to the single run's bytes, and a stopped run resumes to the same bytes.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

/// `simulate` of `case` (a JSON object's text) in `dir`: the summary.
fn simulate(dir: &Path, name: &str, case: &serde_json::Value) -> serde_json::Value {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, case.to_string()).unwrap();
    let text = ok(&["simulate", &s(&path), "--out", &s(&dir.join(name)), "--json"]);
    serde_json::from_str(text.trim()).unwrap()
}

/// The paper's rounded flat, 2 passages a run.
fn paper_flat() -> serde_json::Value {
    serde_json::json!({"flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006, "flat_passages": 2})
}

/// One-wheel and bogie points, two axle spacings and the flat on either wheel, on every track
/// model (both rails, continuous and on sleepers), in one sweep.
const MIXED: &str = r#"{
  "name": "bogie-mixed",
  "base": {"flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006, "flat_passages": 2},
  "grid": {"speed_m_s": [31], "axle_spacing_m": [2.5, 3.0], "flat_wheel": ["leading", "trailing"],
           "vehicle_model": ["vehicle", "bogie"]},
  "zip": [{"rail_model": ["euler", "timoshenko", "euler", "timoshenko"],
           "support": ["continuous", "continuous", "discrete", "discrete"]}]
}"#;

#[test]
fn a_mixed_sweep_gives_simulates_numbers_on_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("mixed.json");
    std::fs::write(&study, MIXED).unwrap();
    let out1 = dir.path().join("one");
    let out2 = dir.path().join("two");
    ok(&["sweep", &s(&study), "--out", &s(&out1), "--quiet", "--threads", "1"]);
    ok(&["sweep", &s(&study), "--out", &s(&out2), "--quiet", "--threads", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("peaks.parquet")).unwrap();
    assert_eq!(bytes(&out1), bytes(&out2), "peaks.parquet differs between 1 and 2 threads");

    let (peaks, _) = read_parquet(&out1.join("peaks.parquet")).unwrap();
    assert_eq!(peaks.rows(), 32);
    let col = |name: &str| peaks.f64s(name).unwrap_or_else(|| panic!("column {name}")).to_vec();
    let (speed, spacing) = (col("speed_m_s"), col("axle_spacing_m"));
    let (peak, other) = (col("peak_force_n"), col("other_wheel_peak_force_n"));
    let strs = |name: &str| peaks.strs(name).unwrap_or_else(|| panic!("column {name}")).to_vec();
    let (models, wheels, rails, supports) =
        (strs("vehicle_model"), strs("flat_wheel"), strs("rail_model"), strs("support"));
    let mut bogie_peaks = Vec::new();
    for r in 0..peaks.rows() {
        let mut case = paper_flat();
        let o = case.as_object_mut().unwrap();
        o.insert("speed_m_s".into(), speed[r].into());
        o.insert("axle_spacing_m".into(), spacing[r].into());
        o.insert("flat_wheel".into(), wheels[r].clone().into());
        o.insert("vehicle_model".into(), models[r].clone().into());
        o.insert("rail_model".into(), rails[r].clone().into());
        o.insert("support".into(), supports[r].clone().into());
        let summary = simulate(dir.path(), &format!("row{r}"), &case);
        let track = format!("{} rail, {}", rails[r], supports[r]);
        let what = format!("row {r} ({} {} a = {} m, {} m/s, {track})", models[r], wheels[r], spacing[r], speed[r]);
        assert_eq!(summary["peak_force_n"].as_f64().unwrap().to_bits(), peak[r].to_bits(), "{what}");
        if models[r] == "bogie" {
            let o = summary["other_wheel_peak_force_n"].as_f64().unwrap();
            assert_eq!(o.to_bits(), other[r].to_bits(), "{what}: the other wheel");
            // The other wheel runs on the rail the flat wheel's impact shook: above P0 = 100 kN, and
            // far below the flat wheel's peak.
            assert!(o > 100_000.0 && o < 0.8 * peak[r], "{what}: other wheel {o} N, flat wheel {} N", peak[r]);
            bogie_peaks.push((track, spacing[r], wheels[r].clone(), peak[r]));
        } else {
            assert!(other[r].is_nan(), "{what}: the one-wheel vehicle has no other wheel");
        }
    }
    // The axle spacing matters to the bogie: the cache did not hand one spacing's kernels to the other.
    assert_eq!(bogie_peaks.len(), 16);
    for (track, a, wheel, p) in &bogie_peaks {
        if *a == 2.5 {
            let q = bogie_peaks.iter().find(|(t2, a2, w2, _)| t2 == track && *a2 == 3.0 && w2 == wheel).unwrap().3;
            assert!(*p != q, "{wheel} wheel on the {track}: the same peak {p} N at both axle spacings");
        }
    }
}

#[test]
fn a_bogie_limit_search_brackets_its_threshold_with_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("limit.json");
    std::fs::write(
        &study,
        r#"{"name": "bogie-limit",
            "base": {"vehicle_model": "bogie", "flat_shape": "rounded", "flat_length_m": 0.072,
                     "flat_depth_m": 0.0006, "flat_passages": 2},
            "grid": {"flat_wheel": ["leading", "trailing"], "support": ["continuous", "discrete"]},
            "limit": {"parameter": "speed_m_s", "from": 10, "to": 40, "resolution": 5, "tolerance": 0.5,
                      "field": "peak_force_n", "threshold": 250000}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (limits, _) = read_parquet(&out.join("limits.parquet")).unwrap();
    assert_eq!(limits.rows(), 4);
    let status = limits.strs("status").unwrap();
    let (below, above) = (limits.f64s("limit_value").unwrap(), limits.f64s("exceeded_value").unwrap());
    let supports = limits.strs("support").unwrap();
    for (r, wheel) in limits.strs("flat_wheel").unwrap().iter().enumerate() {
        let support = &supports[r];
        assert_eq!(status[r], "ok", "{wheel}, {support}");
        assert!(
            above[r] - below[r] <= 0.5 + 1e-12 && above[r] > below[r],
            "{wheel}, {support}: {} .. {}",
            below[r],
            above[r]
        );
        let at = |v: f64, name: &str| {
            let mut case = paper_flat();
            let o = case.as_object_mut().unwrap();
            o.insert("vehicle_model".into(), "bogie".into());
            o.insert("flat_wheel".into(), wheel.clone().into());
            o.insert("support".into(), support.clone().into());
            o.insert("speed_m_s".into(), v.into());
            simulate(dir.path(), name, &case)["peak_force_n"].as_f64().unwrap()
        };
        let (p_below, p_above) = (at(below[r], &format!("below{r}")), at(above[r], &format!("above{r}")));
        assert!(
            p_below <= 250_000.0 && p_above > 250_000.0,
            "{wheel}, {support}: {p_below} N at {} m/s, {p_above} N at {} m/s",
            below[r],
            above[r]
        );
    }
}

/// 2 × 3 × 2 bogie points in 2-point parts: enough parts to stop after one and resume.
const GRID: &str = r#"{
  "name": "bogie-grid",
  "base": {"vehicle_model": "bogie", "flat_shape": "rounded", "flat_depth_m": 0.0006, "flat_passages": 2},
  "grid": {"flat_wheel": ["leading", "trailing"], "speed_m_s": [10, 20, 30], "flat_length_m": [0.05, 0.072]},
  "map": {"levels": [200000]}
}"#;

#[test]
fn a_bogie_sweep_maps_shards_and_resumes_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("grid.json");
    std::fs::write(&study, GRID).unwrap();
    let single = dir.path().join("single");
    ok(&["sweep", &s(&study), "--out", &s(&single), "--quiet"]);
    let expected = std::fs::read(single.join("peaks.parquet")).unwrap();
    let (peaks, _) = read_parquet(&single.join("peaks.parquet")).unwrap();
    assert_eq!(peaks.rows(), 12);

    // The map of the first two numeric axes, in one panel per flat wheel: a cell per point,
    // holding the table's value.
    let svg = std::fs::read_to_string(single.join("map.svg")).unwrap();
    let cells: Vec<&str> = svg.lines().filter(|l| l.contains("class=\"cell\"")).collect();
    assert_eq!(cells.len(), 12, "a cell per point");
    for p in peaks.f64s("peak_force_n").unwrap() {
        assert!(cells.iter().any(|c| c.contains(&format!("data-value=\"{p}\""))), "no cell holds {p} N");
    }

    // Shards, merged: the same file.
    let sharded = dir.path().join("sharded");
    for k in 0..3 {
        ok(&["sweep", &s(&study), "--out", &s(&sharded), "--quiet", "--shard", &format!("{k}/3")]);
    }
    ok(&["merge", &s(&sharded)]);
    assert_eq!(std::fs::read(sharded.join("peaks.parquet")).unwrap(), expected, "shards merged differ");

    // Stopped dead after the first checkpoint part, then resumed: the same file.
    let resumed = dir.path().join("resumed");
    let args = ["sweep", &s(&study), "--out", &s(&resumed), "--quiet", "--resume"];
    let run = faulted("abort-after-part=1", &args);
    assert_eq!(run.status.code(), Some(137), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(!resumed.join("peaks.parquet").exists());
    let line = ok(&args);
    let computed: usize = line
        .split(" computed")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of computed points in {line:?}"));
    assert!(computed < 12, "the resumed run recomputed every point: {line}");
    assert_eq!(std::fs::read(resumed.join("peaks.parquet")).unwrap(), expected, "resumed output differs");
}

/// Issue 22's check of the two methods: every point of the bundled `studies/bogie.json` (both
/// vehicles, the flat on either wheel, both supports, 5-40 m/s) by the literal method agrees with
/// the fast method within 10⁻⁴ on the flat wheel's and the other wheel's peaks.
#[test]
fn the_literal_and_fast_methods_agree_on_every_point_of_the_bundled_bogie_study() {
    let dir = tempfile::tempdir().unwrap();
    let bundled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study("bogie.json")).unwrap()).unwrap();
    let run = |method: &str| {
        let mut study = bundled.clone();
        study["base"]["solver_method"] = method.into();
        let path = dir.path().join(format!("{method}.json"));
        std::fs::write(&path, study.to_string()).unwrap();
        let out = dir.path().join(method);
        ok(&["sweep", &s(&path), "--out", &s(&out), "--quiet"]);
        read_parquet(&out.join("peaks.parquet")).unwrap().0
    };
    let (fast, literal) = (run("fast"), run("literal"));
    assert_eq!(fast.rows(), 216);
    assert!(fast.strs("status").unwrap().iter().chain(literal.strs("status").unwrap()).all(|s| s == "ok"));
    let models = fast.strs("vehicle_model").unwrap();
    let mut worst = (0.0_f64, String::new());
    for field in ["peak_force_n", "other_wheel_peak_force_n"] {
        let (a, b) = (fast.f64s(field).unwrap(), literal.f64s(field).unwrap());
        for r in 0..fast.rows() {
            if field == "other_wheel_peak_force_n" && models[r] != "bogie" {
                assert!(a[r].is_nan() && b[r].is_nan(), "row {r}: one wheel has no other wheel");
                continue;
            }
            let d = rel(a[r], b[r]);
            assert!(d < 1e-4, "row {r} {field}: fast {} literal {}", a[r], b[r]);
            if d > worst.0 {
                worst = (d, format!("row {r} {field}"));
            }
        }
    }
    eprintln!("the worst difference of the two methods: {:.2e} ({})", worst.0, worst.1);
}

/// The same check on sleepers by the default quadrature (the corrected one, which the bundled
/// study does not take: it pins the product rule): the bundled study's points on sleepers at
/// 5, 15, 25, 35 and 40 m/s, both vehicles and the flat on either wheel, by the literal method
/// agree with the fast method within 10⁻⁴ on the flat wheel's and the other wheel's peaks
/// (measured: to 10⁻¹⁵, the FFT's rounding; the sleepers' forces by the fast method's fits, within
/// their bound).
#[test]
fn on_sleepers_by_the_default_quadrature_the_methods_agree_on_the_bundled_bogie_points() {
    let dir = tempfile::tempdir().unwrap();
    let mut bundled: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study("bogie.json")).unwrap()).unwrap();
    let base = bundled["base"].as_object_mut().unwrap();
    base.remove("time_quadrature");
    base.remove("green_max_frequency_hz");
    bundled["grid"] = serde_json::json!({"support": ["discrete"], "speed_m_s": [5.0, 15.0, 25.0, 35.0, 40.0]});
    let run = |method: &str| {
        let mut study = bundled.clone();
        study["base"]["solver_method"] = method.into();
        let path = dir.path().join(format!("{method}.json"));
        std::fs::write(&path, study.to_string()).unwrap();
        let out = dir.path().join(method);
        ok(&["sweep", &s(&path), "--out", &s(&out), "--quiet"]);
        read_parquet(&out.join("peaks.parquet")).unwrap().0
    };
    let (fast, literal) = (run("fast"), run("literal"));
    assert_eq!(fast.rows(), 15);
    let models = fast.strs("vehicle_model").unwrap();
    let mut worst = 0.0_f64;
    for field in ["peak_force_n", "other_wheel_peak_force_n"] {
        let (a, b) = (fast.f64s(field).unwrap(), literal.f64s(field).unwrap());
        for r in 0..fast.rows() {
            if field == "other_wheel_peak_force_n" && models[r] != "bogie" {
                continue;
            }
            let d = rel(a[r], b[r]);
            assert!(d < 1e-4, "row {r} {field}: fast {} literal {}", a[r], b[r]);
            worst = worst.max(d);
        }
    }
    eprintln!("on sleepers, corrected: the worst difference of the two methods {worst:.2e}");
}
