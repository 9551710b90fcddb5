//! A sweep stopped after any checkpoint part (fault injection, `WHEELFLAT_FAULT`) resumes and
//! loses nothing; a panic is one point's status; checkpoints refuse a changed study; nothing
//! half-written ever sits at a final path; the track part is computed once per track.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

const STUDY: &str = r#"{
  "name": "killme",
  "description": "a sweep of ten checkpoint parts or so, to be stopped after several",
  "base": {"flat_passages": 4, "time_step_s": 4e-5},
  "grid": {
    "pad_stiffness_n_m2": [2e8, 4e8],
    "static_load_n": [44000, 100000],
    "speed_m_s": {"start": 3, "stop": 40, "step": 0.5}
  }
}"#;

/// Every file under `dir` is either a complete Parquet file or a temporary `.…tmp` name.
fn no_half_written_files(dir: &Path) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            no_half_written_files(&path);
        } else if name.ends_with(".parquet") {
            read_parquet(&path).unwrap_or_else(|e| panic!("{} is at a final path but unreadable: {e}", path.display()));
        } else {
            let finished_output = name.ends_with(".json") || name.ends_with(".svg");
            // The output's lock file (wheelflat_sweep::lock) stays, empty or holding a PID.
            let lock = name.starts_with(".lock-");
            assert!(
                finished_output || lock || (name.starts_with('.') && name.ends_with(".tmp")),
                "unexpected file {name}"
            );
        }
    }
}

/// The checkpoint parts in `dir`.
fn parts_in(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with("part-")).count())
        .unwrap_or(0)
}

/// A run stopped dead after its 2nd, then (resumed) its 3rd and its 1st checkpoint part, as a kill
/// at those moments stops it, leaves only whole files and the parts saved so far; resuming then
/// computes the rest and writes the same bytes as an uninterrupted run.
#[test]
fn a_run_stopped_after_any_part_then_resumed_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("killme.json");
    std::fs::write(&study, STUDY).unwrap();
    let whole = dir.path().join("whole");
    ok(&["sweep", &s(&study), "--out", &s(&whole), "--quiet"]);
    let expected = std::fs::read(whole.join("peaks.parquet")).unwrap();

    let out = dir.path().join("killed");
    let args = ["sweep", &s(&study), "--out", &s(&out), "--quiet", "--resume"];
    let mut saved = 0;
    for k in [2, 3, 1] {
        let run = faulted(&format!("abort-after-part={k}"), &args);
        let msg = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(137), "{msg}");
        assert!(msg.contains(&format!("aborting after part {k}")), "{msg}");
        saved += k;
        assert_eq!(parts_in(&out.join("parts")), saved, "the parts of every stopped run are kept");
        assert!(!out.join("peaks.parquet").exists());
        no_half_written_files(&out);
    }
    // Finish: only the points not in the parts are computed.
    let kept: usize = std::fs::read_dir(out.join("parts"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("part-"))
        .map(|e| read_parquet(&e.path()).unwrap().0.rows())
        .sum();
    assert!(kept >= 32 * saved, "{kept} points in {saved} parts");
    let line = ok(&args);
    assert!(line.contains(&format!("300 points, 0 failed, {} computed", 300 - kept)), "{line}");
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), expected, "resumed output differs");
    assert!(!out.join("parts").exists(), "checkpoints are removed once peaks.parquet is written");
}

/// A write that fails after the first part ends the run (exit 1, naming the part); the part saved
/// stays, and `--resume` writes the same bytes as a run that never failed.
#[test]
fn a_failed_part_write_ends_the_run_and_resume_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("s.json");
    std::fs::write(&study, STUDY).unwrap();
    let whole = dir.path().join("whole");
    ok(&["sweep", &s(&study), "--out", &s(&whole), "--quiet"]);
    let out = dir.path().join("out");
    let run = faulted("fail-write-after-part=1", &["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let msg = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{msg}");
    assert!(msg.contains("part-") && msg.contains("injected write failure after part 1"), "{msg}");
    assert_eq!(parts_in(&out.join("parts")), 1);
    assert!(!out.join("peaks.parquet").exists());
    no_half_written_files(&out);
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--resume"]);
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), std::fs::read(whole.join("peaks.parquet")).unwrap());
    // A malformed fault is bad input, refused before anything is written.
    let bad = faulted("abort-after-part=soon", &["sweep", &s(&study), "--out", &s(&dir.path().join("bad")), "--quiet"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("WHEELFLAT_FAULT=abort-after-part=soon"));
}

/// A panic inside one point (injected at point 7) is that point's failed status; every other
/// point runs, with the same numbers as in a run without it.
#[test]
fn a_panic_in_one_point_is_its_status_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("p.json");
    std::fs::write(
        &study,
        r#"{"name": "panic", "base": {"duration_s": 0.15, "first_flat_time_s": 0.05},
            "grid": {"static_load_n": [44000, 100000], "speed_m_s": {"start": 10, "stop": 40, "step": 5}}}"#,
    )
    .unwrap();
    let (clean, hit) = (dir.path().join("clean"), dir.path().join("hit"));
    ok(&["sweep", &s(&study), "--out", &s(&clean), "--quiet"]);
    let run = faulted("panic-at-point=7", &["sweep", &s(&study), "--out", &s(&hit), "--quiet"]);
    let line = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(line.contains("14 points, 1 failed"), "{line}");
    let (a, _) = read_parquet(&clean.join("peaks.parquet")).unwrap();
    let (b, _) = read_parquet(&hit.join("peaks.parquet")).unwrap();
    let status = b.strs("status").unwrap();
    assert_eq!(status[7], "panicked: WHEELFLAT_FAULT: injected panic at point 7");
    let (pa, pb) = (a.f64s("peak_force_n").unwrap(), b.f64s("peak_force_n").unwrap());
    assert!(pb[7].is_nan());
    for r in (0..14).filter(|&r| r != 7) {
        assert_eq!(status[r], "ok");
        assert_eq!(pa[r].to_bits(), pb[r].to_bits(), "point {r}");
    }
}

#[test]
fn resume_refuses_a_changed_study_and_a_fresh_run_refuses_old_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("s.json");
    std::fs::write(&study, STUDY).unwrap();
    let out = dir.path().join("out");
    // Leave checkpoints behind: a run stopped after its first part.
    let stopped = faulted("abort-after-part=1", &["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    assert_eq!(stopped.status.code(), Some(137));
    assert!(out.join("parts/manifest.json").exists());
    let again = wheelflat(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    std::fs::write(&study, STUDY.replace("\"step\": 0.5", "\"step\": 2")).unwrap();
    let changed = wheelflat(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--resume"]);
    assert_eq!(changed.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&changed.stderr);
    assert!(msg.contains("changed") && msg.contains("grid"), "{msg}");
    assert!(!out.join("peaks.parquet").exists());
    // The same axes in another order are another grid order: refused too, and said so.
    let reordered = STUDY.replace(
        r#""pad_stiffness_n_m2": [2e8, 4e8],
    "static_load_n": [44000, 100000],"#,
        r#""static_load_n": [44000, 100000],
    "pad_stiffness_n_m2": [2e8, 4e8],"#,
    );
    assert_ne!(reordered, STUDY);
    std::fs::write(&study, reordered).unwrap();
    let swapped = wheelflat(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--resume"]);
    assert_eq!(swapped.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&swapped.stderr);
    assert!(msg.contains("another order"), "{msg}");
    assert!(!out.join("peaks.parquet").exists());
}

#[test]
fn the_track_part_is_computed_once_per_track() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("cache.json");
    std::fs::write(
        &study,
        r#"{"name": "cache", "description": "many speeds, flats and loads on two pads",
            "base": {"duration_s": 0.15, "first_flat_time_s": 0.05},
            "grid": {"pad_stiffness_n_m2": [2e8, 4e8], "static_load_n": [44000, 70000, 100000],
                     "vehicle_model": ["vehicle", "wheel_only"], "speed_m_s": {"start": 10, "stop": 40, "step": 5}},
            "zip": [{"flat_length_m": [0.04, 0.072, 0.12], "flat_depth_m": [0.0003, 0.0006, 0.0016]}]}"#,
    )
    .unwrap();
    let line = ok(&["sweep", &s(&study), "--out", &s(&dir.path().join("out")), "--quiet"]);
    assert!(line.contains("252 points, 0 failed"), "{line}");
    // Two pads, each on two frequency grids (the automatic f_max is 20 kHz from 30 m/s).
    assert!(line.contains(", 4 track Green's functions"), "{line}");
}

#[test]
fn a_failing_point_becomes_its_status_and_the_others_go_on() {
    // A 5 ms horizon is too short for the soft pad's decay (|g_w(T)| above 1% of the peak), so
    // that point is refused when it runs; the stiff one is fine.
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("guard.json");
    std::fs::write(
        &study,
        r#"{"name": "guard", "base": {"duration_s": 0.3, "green_horizon_s": 0.02},
            "grid": {"ballast_damping_n_s_m2": [1.17e5, 2.0e3], "speed_m_s": [10, 20]}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let line = ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    let status = t.strs("status").unwrap();
    let peaks = t.f64s("peak_force_n").unwrap();
    println!("{line}\n{status:?}");
    assert_eq!(&status[..2], &["ok", "ok"]);
    for r in 2..4 {
        assert!(status[r].contains("green_horizon_s") && status[r].contains("decay"), "{}", status[r]);
        assert!(peaks[r].is_nan());
    }
    assert!(line.contains("2 failed"), "{line}");
    // The same case alone: refused as bad input (exit code 2), nothing written.
    let case = dir.path().join("case.json");
    std::fs::write(&case, r#"{"duration_s": 0.3, "green_horizon_s": 0.02, "ballast_damping_n_s_m2": 2.0e3}"#).unwrap();
    let r = wheelflat(&["simulate", &s(&case), "--out", &s(&dir.path().join("single"))]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("green_horizon_s"));
    assert!(std::fs::read_dir(dir.path().join("single")).map(|d| d.count()).unwrap_or(0) == 0);
}

#[test]
fn a_sweep_with_nothing_to_plot_still_succeeds() {
    // No numeric axis: the table and the dataset are complete, the chart is left out (exit 0).
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("models.json");
    std::fs::write(
        &study,
        r#"{"name": "models", "base": {"duration_s": 0.2}, "grid": {"vehicle_model": ["vehicle", "wheel_only"]}}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let r = wheelflat(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("no chart"));
    let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert_eq!(t.rows(), 2);
    assert!(out.join("dataset/vehicle_model=wheel_only/part-0.parquet").exists());
    assert!(!out.join("peaks.svg").exists());
}

#[test]
fn a_write_failure_while_running_is_exit_code_1_and_leaves_no_partial_file() {
    // The folder is writable, but history.parquet cannot be renamed into place: it is a folder.
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case.json");
    std::fs::write(&case, r#"{"duration_s": 0.2}"#).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("history.parquet").join("blocker")).unwrap();
    let r = wheelflat(&["simulate", &s(&case), "--out", &s(&out)]);
    assert_eq!(r.status.code(), Some(1), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("history.parquet"));
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, vec!["history.parquet".to_string()], "no temporary or partial file is left: {names:?}");
    assert!(out.join("history.parquet").is_dir());
}
