//! Studies with file parameters (`wheel_profile_file`, `rail_profile_file`, `rail_roughness` as a
//! band table): paths relative to the study file, as `simulate` takes them relative to the case
//! file; each file read once for the study; the same errors as `simulate`'s; and checkpoints and
//! finished outputs that know the files' contents, so that an edited file is not resumed as the
//! old one.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

/// A dipped weld as a rail profile table: η = −(e/2)(1 − cos(2π(x − 1)/L)), L = 0.2 m,
/// e = `depth_m`, 21 rows.
fn dip_table(depth_m: f64) -> String {
    let mut s = String::from("x_m,rail_height_m\n");
    for i in 0..=20 {
        let u = 0.01 * i as f64;
        let eta = -0.5 * depth_m * (1.0 - (2.0 * std::f64::consts::PI * u / 0.2).cos());
        s += &format!("{},{eta:e}\n", 1.0 + u);
    }
    s
}

/// A band table: three of ISO 3095's bands, 10 dB up.
const BANDS: &str = "wavelength_m,level_db\n0.1,12.0\n0.05,7.0\n0.02,2.0\n";

/// A folder with `tables/dip.csv`, `tables/bands.csv`, a copy of the chord-flat wheel table, and
/// `study.json` naming them relative to itself.
fn folder(dir: &Path, study: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir.join("tables")).unwrap();
    std::fs::write(dir.join("tables/dip.csv"), dip_table(0.0003)).unwrap();
    std::fs::write(dir.join("tables/bands.csv"), BANDS).unwrap();
    std::fs::copy(reference().join("irregularity/profiles/wheel_chord_flat_72mm.csv"), dir.join("tables/chord.csv"))
        .unwrap();
    let path = dir.join("study.json");
    std::fs::write(&path, study).unwrap();
    path
}

const FILES_STUDY: &str = r#"{
  "name": "files",
  "description": "every file parameter in one study, one of them swept",
  "base": {"flat_shape": "profile", "wheel_profile_file": "tables/chord.csv", "rail_profile_file": "tables/dip.csv",
           "duration_s": 0.2, "first_flat_time_s": 0.08},
  "grid": {"rail_roughness": ["tables/bands.csv", "none"], "speed_m_s": [20, 30]}
}"#;

/// A study takes every file parameter, relative to its own folder (run from another working
/// folder), and each point gives the numbers `simulate` gives for the same case from a case file
/// beside the tables, to the bit. The file parameters are string columns holding the paths as given.
#[test]
fn a_study_reads_its_files_relative_to_itself_and_gives_simulates_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let study = folder(&dir.path().join("here"), FILES_STUDY);
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (t, meta) = read_parquet(&out.join("peaks.parquet")).unwrap();
    assert_eq!(t.strs("status").unwrap(), ["ok"; 4]);
    assert_eq!(t.strs("rail_roughness").unwrap()[0], "tables/bands.csv");
    assert_eq!(t.strs("rail_profile_file").unwrap()[3], "tables/dip.csv");
    let files = meta.iter().find(|(k, _)| k == "wheelflat.files").map(|(_, v)| v.clone()).unwrap();
    assert!(files.contains("tables/dip.csv") && files.contains("fnv1a64"), "{files}");
    let peaks = t.f64s("peak_force_n").unwrap();
    let maxes = t.f64s("max_force_n").unwrap();
    for (row, (roughness, speed)) in
        [("tables/bands.csv", 20), ("tables/bands.csv", 30), ("none", 20), ("none", 30)].into_iter().enumerate()
    {
        let case = dir.path().join("here").join(format!("case{row}.json"));
        std::fs::write(
            &case,
            format!(
                r#"{{"flat_shape": "profile", "wheel_profile_file": "tables/chord.csv", "rail_profile_file": "tables/dip.csv",
                     "duration_s": 0.2, "first_flat_time_s": 0.08, "rail_roughness": "{roughness}", "speed_m_s": {speed}}}"#
            ),
        )
        .unwrap();
        let text = ok(&["simulate", &s(&case), "--out", &s(&dir.path().join(format!("sim{row}"))), "--json"]);
        let summary: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!(summary["peak_force_n"].as_f64().unwrap().to_bits(), peaks[row].to_bits(), "row {row}");
        assert_eq!(summary["max_force_n"].as_f64().unwrap().to_bits(), maxes[row].to_bits(), "row {row}");
    }
    // The rough rail and the smooth one differ; the flat's impact is there in both.
    assert!(peaks[0] != peaks[2] && peaks[2] > 200e3, "{peaks:?}");
}

/// A missing file and a bad one get `simulate`'s errors (the parameter, the file, the line), with
/// the study file named, before any work (exit 2).
#[test]
fn a_studys_bad_files_are_refused_as_simulate_refuses_them() {
    let dir = tempfile::tempdir().unwrap();
    let study = folder(dir.path(), &FILES_STUDY.replace("tables/dip.csv", "tables/nope.csv"));
    let run = wheelflat(&["sweep", &s(&study), "--out", &s(&dir.path().join("o")), "--quiet"]);
    let msg = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("study.json")
            && msg.contains("parameter `rail_profile_file`: file `tables/nope.csv`: cannot read"),
        "{msg}"
    );
    let study = folder(dir.path(), FILES_STUDY);
    std::fs::write(dir.path().join("tables/bands.csv"), "wavelength_m,level_db\n0.1,12.0\n0.07,3.0\n").unwrap();
    let run = wheelflat(&["sweep", &s(&study), "--out", &s(&dir.path().join("o")), "--quiet"]);
    let msg = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{msg}");
    assert!(msg.contains("parameter `rail_roughness`: file `tables/bands.csv`, line 3"), "{msg}");
}

const RESUME_STUDY: &str = r#"{
  "name": "edited",
  "description": "a weld given as a rail profile, 81 speeds: three checkpoint parts",
  "base": {"flat_shape": "none", "rail_profile_file": "tables/dip.csv", "duration_s": 0.12},
  "grid": {"speed_m_s": {"start": 20, "stop": 40, "step": 0.25}}
}"#;

/// Checkpoints and finished outputs know the files' contents: after the rail profile is edited, a
/// stopped run is not resumed (the message says the files' hashes changed) and a finished output
/// is not accepted; with the file as it was, the resumed run writes the bytes of an uninterrupted
/// one. The edited profile's own run gives other numbers.
#[test]
fn an_edited_file_is_not_resumed_as_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let study = folder(dir.path(), RESUME_STUDY);
    let whole = dir.path().join("whole");
    ok(&["sweep", &s(&study), "--out", &s(&whole), "--quiet"]);
    let expected = std::fs::read(whole.join("peaks.parquet")).unwrap();

    let out = dir.path().join("stopped");
    let args = ["sweep", &s(&study), "--out", &s(&out), "--quiet", "--resume"];
    let run = faulted("abort-after-part=1", &args);
    assert_eq!(run.status.code(), Some(137), "{}", String::from_utf8_lossy(&run.stderr));
    // The same path, another content: refused, nothing computed.
    std::fs::write(dir.path().join("tables/dip.csv"), dip_table(0.0006)).unwrap();
    let refused = wheelflat(&args);
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{msg}");
    assert!(msg.contains("cannot resume") && msg.contains("files (their contents' hashes)"), "{msg}");
    // A finished output of the old file is not taken for the edited one's either.
    let again = wheelflat(&["sweep", &s(&study), "--out", &s(&whole), "--quiet", "--resume"]);
    let msg = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(2), "{msg}");
    assert!(msg.contains("cannot resume") && msg.contains("wheelflat.files"), "{msg}");
    let edited = dir.path().join("edited");
    ok(&["sweep", &s(&study), "--out", &s(&edited), "--quiet"]);
    let (a, _) = read_parquet(&whole.join("peaks.parquet")).unwrap();
    let (b, _) = read_parquet(&edited.join("peaks.parquet")).unwrap();
    let (pa, pb) = (a.f64s("max_force_n").unwrap(), b.f64s("max_force_n").unwrap());
    assert!(pa.iter().zip(pb).all(|(x, y)| y > x), "twice as deep a dip, more force at every speed");
    // The file as it was: the stopped run resumes and writes the uninterrupted run's bytes.
    std::fs::write(dir.path().join("tables/dip.csv"), dip_table(0.0003)).unwrap();
    ok(&args);
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), expected, "resumed output differs");
}
