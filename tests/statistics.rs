//! Statistics over realisations through the binary: `statistics.parquet` holds, per combination of
//! the other axes, the count, mean, standard deviation, quantiles, minimum and maximum of the
//! points' own values in `peaks.parquet`; `statistics.svg` draws a band per combination; a bad
//! block is refused naming its field (exit 2).

mod common;
use common::{ok, s, wheelflat};
use wheelflat_sweep::table::read_parquet;

#[test]
fn statistics_summarise_the_points_of_each_combination() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("study.json");
    // Three flat depths stand for three realisations at each of two speeds and two loads.
    std::fs::write(
        &study,
        r#"{"name": "stats", "base": {"flat_passages": 2},
            "grid": {"speed_m_s": [15, 30], "static_load_n": [60000, 100000],
                     "flat_depth_m": [0.0004, 0.0006, 0.0008]},
            "statistics": {"over": "flat_depth_m", "fields": ["peak_force_n", "peak_bending_moment_nm"],
                           "quantiles": [0.25, 0.5, 0.95]}}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (peaks, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    let (stats, meta) = read_parquet(&out.join("statistics.parquet")).unwrap();
    assert!(meta.iter().any(|(k, _)| k == "wheelflat.engine_version"), "{meta:?}");
    assert_eq!(stats.rows(), 4);
    assert_eq!(stats.f64s("speed_m_s").unwrap(), &[15.0, 15.0, 30.0, 30.0]);
    assert_eq!(stats.f64s("static_load_n").unwrap(), &[60000.0, 100000.0, 60000.0, 100000.0]);
    assert!(stats.column("flat_depth_m").is_none());
    assert_eq!(stats.f64s("count").unwrap(), &[3.0; 4]);
    for field in ["peak_force_n", "peak_bending_moment_nm"] {
        let y = peaks.f64s(field).unwrap();
        for row in 0..4 {
            // The grid's last axis varies fastest: the three depths of row r are 3r..3r+3.
            let mut x = y[3 * row..3 * row + 3].to_vec();
            x.sort_by(f64::total_cmp);
            let mean = x.iter().sum::<f64>() / 3.0;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0;
            let col = |suffix: &str| stats.f64s(&format!("{field}_{suffix}")).unwrap()[row];
            assert_eq!(col("min"), x[0]);
            assert_eq!(col("max"), x[2]);
            assert_eq!(col("p50"), x[1], "the median of three is the middle one");
            // (n − 1)·q = 0.5 and 1.9: half way from the first to the second, and 90% from the
            // second to the third.
            assert!((col("p25") - (x[0] + 0.5 * (x[1] - x[0]))).abs() <= 1e-9 * x[2]);
            assert!((col("p95") - (x[1] + 0.9 * (x[2] - x[1]))).abs() <= 1e-9 * x[2]);
            assert!((col("mean") - mean).abs() <= 1e-12 * mean);
            assert!((col("std") - var.sqrt()).abs() <= 1e-9 * var.sqrt());
            // A deeper flat hits harder: the realisations really differ.
            assert!(col("std") > 0.01 * mean, "{field} row {row}: {x:?}");
        }
    }
    // One band per load (speed is the x axis): a dark and a light polygon each, and the legend.
    let svg = std::fs::read_to_string(out.join("statistics.svg")).unwrap();
    let bands = |opacity: &str| svg.matches(&format!("<polygon opacity=\"{opacity}\"")).count();
    assert_eq!((bands("0.3"), bands("0.12")), (2, 2), "two bands, each a dark and a light polygon");
    assert!(svg.contains("static_load_n=60000") && svg.contains("static_load_n=100000"));
    assert!(svg.contains("25th to 95th percentile"));
}

#[test]
fn a_bad_statistics_block_is_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (r#"{"over": "speed_m_s", "fields": ["peak_force"]}"#, "statistics.fields[0]"),
        (r#"{"over": "roughness"}"#, "statistics.over"),
        (r#"{"over": "speed_m_s", "quantiles": [0.95, 0.5]}"#, "statistics.quantiles"),
        (r#"{"over": "speed_m_s", "quantiles": [1.5]}"#, "statistics.quantiles"),
        (r#"{"over": "speed_m_s", "median": true}"#, "statistics.median"),
    ];
    for (block, field) in cases {
        let study = tmp.path().join("bad.json");
        std::fs::write(
            &study,
            format!(r#"{{"name": "bad", "grid": {{"speed_m_s": [10, 20]}}, "statistics": {block}}}"#),
        )
        .unwrap();
        let out = wheelflat(&["sweep", &s(&study), "--out", &s(&tmp.path().join("out")), "--quiet"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{block}: {err}");
        assert!(err.contains(field), "{block}: {err}");
    }
}
