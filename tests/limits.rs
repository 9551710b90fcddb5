//! Limit searches through the binary: the answer checked against `simulate` and a plain grid
//! sweep, the statuses `never exceeded` and `exceeded at from` from cases built for them, the
//! same bytes at 1 and 2 threads, and bad limit blocks refused (exit 2, the field named).

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

/// Writes a study file in `dir` and returns its path.
fn write_study(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, text).unwrap();
    s(&path)
}

/// `simulate` of the study's base with these overrides: the summary.
fn simulate_with(dir: &Path, base: &serde_json::Value, overrides: &[(&str, f64)]) -> serde_json::Value {
    let mut case = base.as_object().unwrap().clone();
    for (k, v) in overrides {
        case.insert(k.to_string(), serde_json::json!(v));
    }
    let n = std::fs::read_dir(dir).unwrap().count();
    let path = dir.join(format!("case-{n}.json"));
    std::fs::write(&path, serde_json::Value::Object(case).to_string()).unwrap();
    let text = ok(&["simulate", &s(&path), "--out", &s(&dir.join(format!("sim-{n}"))), "--json"]);
    serde_json::from_str(text.trim()).unwrap()
}

/// Two fresh flats on a loaded wheel, 2 passages a run; the speed at which the peak passes
/// 350 kN, scanned every 2 m/s from 20 to 34 m/s, to 0.25 m/s.
const STUDY: &str = r#"{
  "name": "limit-test",
  "base": {"vehicle_model": "vehicle", "flat_shape": "fresh", "static_load_n": 100000, "flat_passages": 2},
  "grid": {"flat_length_m": [0.06, 0.07]},
  "limit": {"parameter": "speed_m_s", "from": 20, "to": 34, "resolution": 2, "tolerance": 0.25,
            "field": "peak_force_n", "threshold": 350000}
}"#;

#[test]
fn a_limit_study_agrees_with_simulate_and_a_plain_grid() {
    let tmp = tempfile::tempdir().unwrap();
    let study = write_study(tmp.path(), "limit", STUDY);
    let out1 = tmp.path().join("one");
    let stdout = ok(&["sweep", &study, "--out", &s(&out1), "--threads", "1"]);
    // The end-of-run summary prints the short table.
    assert!(stdout.contains("limit_value (m/s)") && stdout.contains("ok"), "{stdout}");
    let out2 = tmp.path().join("two");
    ok(&["sweep", &study, "--out", &s(&out2), "--threads", "2"]);
    let bytes = |d: &Path| std::fs::read(d.join("limits.parquet")).unwrap();
    assert_eq!(bytes(&out1), bytes(&out2), "limits.parquet differs between 1 and 2 threads");
    assert!(std::fs::read_to_string(out1.join("limits.svg")).unwrap().contains("peak_force_n ≤ 350 kN"));

    let (table, meta) = read_parquet(&out1.join("limits.parquet")).unwrap();
    assert_eq!(table.rows(), 2);
    assert!(table.column("speed_m_s").is_none(), "the searched parameter has no column");
    for key in ["wheelflat.study", "wheelflat.limit", "wheelflat.engine_version"] {
        assert!(meta.iter().any(|(k, _)| k == key), "{key} missing");
    }
    let limit: serde_json::Value =
        serde_json::from_str(&meta.iter().find(|(k, _)| k == "wheelflat.limit").unwrap().1).unwrap();
    assert_eq!(limit["threshold"], 350000);
    let col = |n: &str| table.f64s(n).unwrap().to_vec();
    let (lengths, lo, hi, evals) =
        (col("flat_length_m"), col("limit_value"), col("exceeded_value"), col("evaluations"));
    assert_eq!(lengths, vec![0.06, 0.07]);
    assert_eq!(table.strs("status").unwrap(), &["ok".to_string(), "ok".to_string()]);

    // Every scan value below the limit is at or below the threshold: a plain grid of them.
    let scan: Vec<f64> = (0..8).map(|k| 20.0 + 2.0 * k as f64).collect();
    let grid = format!(
        r#"{{"name": "grid", "base": {{"vehicle_model": "vehicle", "flat_shape": "fresh", "static_load_n": 100000, "flat_passages": 2}},
            "grid": {{"flat_length_m": [0.06, 0.07], "speed_m_s": {scan:?}}}}}"#
    );
    let grid_out = tmp.path().join("grid");
    ok(&["sweep", &write_study(tmp.path(), "grid", &grid), "--out", &s(&grid_out), "--quiet"]);
    let (peaks, _) = read_parquet(&grid_out.join("peaks.parquet")).unwrap();
    let (gl, gv, gp) =
        (peaks.f64s("flat_length_m").unwrap(), peaks.f64s("speed_m_s").unwrap(), peaks.f64s("peak_force_n").unwrap());

    let base = serde_json::json!({"vehicle_model": "vehicle", "flat_shape": "fresh", "static_load_n": 100000, "flat_passages": 2});
    for r in 0..2 {
        assert!(hi[r] - lo[r] <= 0.25 && hi[r] > lo[r], "width {} - {}", hi[r], lo[r]);
        assert!(lo[r] >= 20.0 && hi[r] <= 34.0);
        let at_limit = simulate_with(tmp.path(), &base, &[("flat_length_m", lengths[r]), ("speed_m_s", lo[r])]);
        let above = simulate_with(tmp.path(), &base, &[("flat_length_m", lengths[r]), ("speed_m_s", hi[r])]);
        let (p_lo, p_hi) = (at_limit["peak_force_n"].as_f64().unwrap(), above["peak_force_n"].as_f64().unwrap());
        assert!(p_lo <= 350e3, "flat {}: {p_lo} N at the limit {} m/s", lengths[r], lo[r]);
        assert!(p_hi > 350e3, "flat {}: {p_hi} N at {} m/s, the exceeded value", lengths[r], hi[r]);
        let mut below = 0;
        for k in 0..peaks.rows() {
            if gl[k] == lengths[r] && gv[k] <= lo[r] {
                assert!(gp[k] <= 350e3, "scan point {} m/s: {} N above the threshold", gv[k], gp[k]);
                below += 1;
            }
        }
        // The scan stopped at its first exceedance, then bisected 2 m/s down to 0.25 m/s (3 runs).
        assert_eq!(evals[r], (below + 1 + 3) as f64, "flat {}", lengths[r]);
    }
    // The longer flat reaches 350 kN at a lower speed (24.4 and 31.1 m/s at 4 passages, 0.05 m/s).
    assert!(lo[1] < lo[0], "{lo:?}");
}

#[test]
fn never_exceeded_and_exceeded_at_from() {
    let tmp = tempfile::tempdir().unwrap();
    // Without a flat the force stays near P0 = 100 kN: 150 kN is never exceeded, and 50 kN,
    // half the static load, is exceeded at the first speed.
    let study = |threshold: f64| {
        format!(
            r#"{{"name": "status", "base": {{"flat_shape": "none", "flat_passages": 1, "static_load_n": 100000}},
                "limit": {{"parameter": "speed_m_s", "from": 10, "to": 20, "resolution": 5, "tolerance": 1,
                          "field": "peak_force_n", "threshold": {threshold}}}}}"#
        )
    };
    let run = |name: &str, threshold: f64| {
        let out = tmp.path().join(name);
        ok(&["sweep", &write_study(tmp.path(), name, &study(threshold)), "--out", &s(&out)]);
        read_parquet(&out.join("limits.parquet")).unwrap().0
    };
    let never = run("never", 150e3);
    assert_eq!(never.strs("status").unwrap(), &["never exceeded".to_string()]);
    assert_eq!(never.f64s("limit_value").unwrap(), &[20.0]);
    assert!(never.f64s("exceeded_value").unwrap()[0].is_nan());
    assert_eq!(never.f64s("evaluations").unwrap(), &[3.0]);
    let at_from = run("at-from", 50e3);
    assert_eq!(at_from.strs("status").unwrap(), &["exceeded at from".to_string()]);
    assert!(at_from.f64s("limit_value").unwrap()[0].is_nan());
    assert_eq!(at_from.f64s("exceeded_value").unwrap(), &[10.0]);
    assert_eq!(at_from.f64s("evaluations").unwrap(), &[1.0]);
}

/// Any summary field: `loss_of_contact_s` with threshold 0 gives the speed at which contact is
/// first lost (the empty wheel of Fig. 8 on the soft pad loses it from about 10 m/s).
#[test]
fn the_speed_at_which_contact_is_first_lost() {
    let tmp = tempfile::tempdir().unwrap();
    let base = serde_json::json!({"vehicle_model": "vehicle", "static_load_n": 44000, "pad_stiffness_n_m2": 2.0e8,
                                  "flat_length_m": 0.072, "flat_depth_m": 0.0006, "flat_passages": 2});
    let study = format!(
        r#"{{"name": "contact", "base": {base},
            "limit": {{"parameter": "speed_m_s", "from": 4, "to": 20, "resolution": 2, "tolerance": 0.1,
                      "field": "loss_of_contact_s", "threshold": 0}}}}"#
    );
    let out = tmp.path().join("out");
    ok(&["sweep", &write_study(tmp.path(), "contact", &study), "--out", &s(&out)]);
    let (t, _) = read_parquet(&out.join("limits.parquet")).unwrap();
    assert_eq!(t.strs("status").unwrap(), &["ok".to_string()]);
    let (lo, hi) = (t.f64s("limit_value").unwrap()[0], t.f64s("exceeded_value").unwrap()[0]);
    assert!(hi - lo <= 0.1 && lo > 4.0 && hi < 20.0, "{lo} {hi}");
    let at = |v: f64| simulate_with(tmp.path(), &base, &[("speed_m_s", v)])["loss_of_contact_s"].as_f64().unwrap();
    assert_eq!(at(lo), 0.0, "contact kept at the limit {lo} m/s");
    assert!(at(hi) > 0.0, "contact lost at {hi} m/s");
}

#[test]
fn bad_limit_blocks_are_exit_2_with_the_field_named() {
    let tmp = tempfile::tempdir().unwrap();
    let good = r#""parameter": "speed_m_s", "from": 5, "to": 50, "resolution": 1, "tolerance": 0.05, "field": "peak_force_n", "threshold": 350000"#;
    let cases: &[(&str, &str, &str)] = &[
        (r#""field": "peak_force_n""#, r#""field": "peak_forse_n""#, "limit.field"),
        (r#""parameter": "speed_m_s""#, r#""parameter": "flat_length_m""#, "limit.parameter"),
        (r#""parameter": "speed_m_s""#, r#""parameter": "static_load_n""#, "limit.parameter"),
        (r#""parameter": "speed_m_s""#, r#""parameter": "flat_shape""#, "limit.parameter"),
        (r#""from": 5"#, r#""from": 50"#, "limit.to"),
        (r#""resolution": 1"#, r#""resolution": 0"#, "limit.resolution"),
        (r#""tolerance": 0.05"#, r#""tolerance": 0"#, "limit.tolerance"),
        (r#""tolerance": 0.05"#, r#""tolerance": 2"#, "limit.tolerance"),
        (r#""threshold": 350000"#, r#""threshold": 350000, "speed": 1"#, "limit.speed"),
        (r#""from": 5"#, r#""from": -5"#, "speed_m_s"),
    ];
    for (from, to, field) in cases {
        let block = good.replace(from, to);
        assert_ne!(block, good, "{to}");
        let text = format!(
            r#"{{"name": "bad", "grid": {{"static_load_n": [44000, 100000]}}, "zip": [{{"flat_length_m": [0.05, 0.1]}}], "limit": {{{block}}}}}"#
        );
        let path = write_study(tmp.path(), "bad", &text);
        let out = tmp.path().join("out");
        let run = wheelflat(&["sweep", &path, "--out", &s(&out)]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{to}: {stderr}");
        assert!(stderr.contains(field), "{to}: stderr does not name {field}: {stderr}");
        assert!(!out.join("limits.parquet").exists());
    }
    // Shards cannot apply to a limit study, nor can a Slurm array.
    let path = write_study(tmp.path(), "good", &format!(r#"{{"name": "good", "limit": {{{good}}}}}"#));
    for args in [
        vec!["sweep", &path, "--shard", "0/2"],
        vec!["slurm", &path, "--shards", "2", "--out", "/nonexistent-wheelflat"],
    ] {
        let run = wheelflat(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("does not apply to a limit study"), "{args:?}: {stderr}");
    }
}

/// A limit study stopped dead after its 3rd checkpoint part, then (resumed) after 3 more (fault
/// injection: exactly what a kill at those moments leaves) and resumed writes the same
/// limits.parquet as an uninterrupted run, byte for byte; left-over checkpoints without
/// --resume, and a changed study with it, are refused.
#[test]
fn a_stopped_limit_study_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    // 12 combinations, most never exceeding 350 kN: about 30 runs each.
    let text = r#"{"name": "resume-limits",
      "base": {"vehicle_model": "vehicle", "flat_shape": "fresh", "flat_passages": 2},
      "grid": {"flat_length_m": [0.02, 0.03, 0.04, 0.05, 0.06, 0.07], "static_load_n": [44000, 100000]},
      "limit": {"parameter": "speed_m_s", "from": 10, "to": 40, "resolution": 1, "tolerance": 0.1,
                "field": "peak_force_n", "threshold": 350000}}"#;
    let study = write_study(tmp.path(), "resume", text);
    let whole = tmp.path().join("whole");
    ok(&["sweep", &study, "--out", &s(&whole), "--threads", "2"]);
    let expected = std::fs::read(whole.join("limits.parquet")).unwrap();
    assert!(!whole.join("limits.parts").exists(), "checkpoints are removed at the end");

    let out = tmp.path().join("killed");
    let parts = |dir: &Path| {
        std::fs::read_dir(dir.join("limits.parts"))
            .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with("part-")).count())
            .unwrap_or(0)
    };
    // One combination a chunk, one chunk a part: stopped with 3, then 6 of the 12 saved.
    for (attempt, saved) in [3usize, 6].into_iter().enumerate() {
        let run = faulted("abort-after-part=3", &["sweep", &study, "--out", &s(&out), "--threads", "2", "--resume"]);
        assert_eq!(run.status.code(), Some(137), "{}", String::from_utf8_lossy(&run.stderr));
        assert_eq!(parts(&out), saved, "attempt {attempt}");
        assert!(!out.join("limits.parquet").exists());
        if attempt == 0 {
            // Left-over checkpoints: a run without --resume is refused, and so is a changed study.
            let run = wheelflat(&["sweep", &study, "--out", &s(&out)]);
            assert_eq!(run.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&run.stderr).contains("--resume"));
            let changed = write_study(tmp.path(), "changed", &text.replace("\"to\": 40", "\"to\": 41"));
            let run = wheelflat(&["sweep", &changed, "--out", &s(&out), "--resume"]);
            assert_eq!(run.status.code(), Some(2));
            assert!(String::from_utf8_lossy(&run.stderr).contains("has changed"));
        }
    }
    let saved = parts(&out);
    let line = ok(&["sweep", &study, "--out", &s(&out), "--threads", "1", "--resume"]);
    println!("{line}");
    assert!(line.contains(&format!("12 combinations ({} computed)", 12 - saved)), "{line}");
    assert_eq!(std::fs::read(out.join("limits.parquet")).unwrap(), expected, "resumed table differs");
    assert!(!out.join("limits.parts").exists());
    // Resuming a finished run computes nothing.
    let again = ok(&["sweep", &study, "--out", &s(&out), "--resume"]);
    assert!(again.contains("12 combinations (0 computed)"), "{again}");
    assert_eq!(std::fs::read(out.join("limits.parquet")).unwrap(), expected);

    // The limits map: one cell per combination, `never exceeded` at `to` (40 m/s), in m/s.
    let map = out.join("limits-map.svg");
    let limits = s(&out.join("limits.parquet"));
    ok(&["map", &limits, "--x", "flat_length_m", "--y", "static_load_n", "--field", "limit_value", "--out", &s(&map)]);
    let svg = std::fs::read_to_string(&map).unwrap();
    assert_eq!(svg.matches("class=\"cell\"").count(), 12);
    assert!(svg.contains("speed limit (m/s)"));
    let (t, _) = read_parquet(&out.join("limits.parquet")).unwrap();
    let never = t.strs("status").unwrap().iter().filter(|s| *s == "never exceeded").count();
    assert!(never >= 1 && svg.matches("data-value=\"40\"").count() == never, "{never}");
}

/// A limit study holds the lock of its output as a sweep does: a second run on the folder while
/// the first runs (held after its first part by fault injection) is refused at once, exit 2,
/// naming the folder and the first one's PID; the first finishes and writes what a lone run writes.
#[test]
fn a_second_limit_run_on_one_folder_is_refused() {
    use std::io::BufRead;
    let tmp = tempfile::tempdir().unwrap();
    let text = r#"{"name": "locked-limits",
      "base": {"vehicle_model": "vehicle", "flat_shape": "fresh", "flat_passages": 2},
      "grid": {"flat_length_m": [0.04, 0.06]},
      "limit": {"parameter": "speed_m_s", "from": 10, "to": 30, "resolution": 2, "tolerance": 0.5,
                "field": "peak_force_n", "threshold": 350000}}"#;
    let study = write_study(tmp.path(), "locked", text);
    let whole = tmp.path().join("whole");
    ok(&["sweep", &study, "--out", &s(&whole), "--threads", "1"]);
    let out = tmp.path().join("out");
    let mut first = std::process::Command::new(env!("CARGO_BIN_EXE_wheelflat"))
        .env("WHEELFLAT_FAULT", "hold-after-part=1")
        .args(["sweep", &study, "--out", &s(&out), "--threads", "1"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(first.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "wheelflat: fault: holding after part 1");
    let pid = first.id();
    for args in [vec!["sweep", &study, "--out", &s(&out)], vec!["sweep", &study, "--out", &s(&out), "--resume"]] {
        let second = wheelflat(&args);
        let msg = String::from_utf8_lossy(&second.stderr);
        assert_eq!(second.status.code(), Some(2), "{args:?}: {msg}");
        assert!(
            msg.contains(&s(&out)) && msg.contains(&format!("PID {pid}")) && msg.contains("limits.parquet"),
            "{msg}"
        );
    }
    assert!(first.try_wait().unwrap().is_none(), "the first still holds");
    drop(first.stdin.take());
    assert!(first.wait().unwrap().success());
    assert_eq!(
        std::fs::read(out.join("limits.parquet")).unwrap(),
        std::fs::read(whole.join("limits.parquet")).unwrap()
    );
    // A panic inside one combination's search is that combination's status; the other's runs.
    let hit = tmp.path().join("hit");
    let run = faulted("panic-at-point=1", &["sweep", &study, "--out", &s(&hit), "--threads", "1"]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stdout).contains("1 failed"));
    let (a, _) = read_parquet(&whole.join("limits.parquet")).unwrap();
    let (b, _) = read_parquet(&hit.join("limits.parquet")).unwrap();
    let status = b.strs("status").unwrap();
    assert_eq!(status[0], a.strs("status").unwrap()[0]);
    assert_eq!(a.f64s("limit_value").unwrap()[0].to_bits(), b.f64s("limit_value").unwrap()[0].to_bits());
    assert_eq!(status[1], "speed_m_s = 10.0: panicked: WHEELFLAT_FAULT: injected panic at point 1");
}
