//! On a real Slurm: `wheelflat slurm` writes the job-array script, Slurm runs it over a 4-task
//! array, the dependent job merges, and the result equals a single-machine run.
//!
//! `make test` (and so CI) starts a single-node Slurm first (.ci/slurm-up.sh) and exports
//! SLURM_CONF. Plain `cargo test` leaves it out (it is `#[ignore]`d); `make test` runs it with
//! `--include-ignored`, and without a working Slurm it fails and says why: it never skips.

mod common;
use common::*;
use std::process::Command;
use std::time::{Duration, Instant};
use wheelflat_sweep::table::read_parquet;

const STUDY: &str = r#"{
  "name": "slurmy",
  "description": "a small study over a 4-task Slurm array",
  "base": {"flat_passages": 2},
  "grid": {"pad_stiffness_n_m2": [2e8, 4e8], "speed_m_s": {"start": 10, "stop": 40, "step": 5}}
}"#;

fn slurm_ready() -> Result<(), String> {
    if std::env::var_os("SLURM_CONF").is_none() {
        return Err(
            "SLURM_CONF is not set: run the tests with `make test`, which starts a single-node Slurm (.ci/slurm-up.sh)"
                .into(),
        );
    }
    // The node may still be finishing an earlier job ("completing"): wait, bounded, for it.
    let t0 = Instant::now();
    loop {
        let out = Command::new("sinfo")
            .args(["-h", "-N", "-o", "%T"])
            .output()
            .map_err(|e| format!("cannot run sinfo: {e}"))?;
        let state = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if out.status.success() && ["idle", "mix", "alloc"].iter().any(|s| state.contains(s)) {
            return Ok(());
        }
        if t0.elapsed() > Duration::from_secs(60) {
            return Err(format!(
                "Slurm is not up after 60 s: sinfo said {state:?} {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

#[test]
#[ignore = "needs Slurm: make test runs it"]
fn a_study_over_a_slurm_job_array_equals_the_single_machine_run() {
    if let Err(why) = slurm_ready() {
        panic!("{why}");
    }
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("slurmy.json");
    std::fs::write(&study, STUDY).unwrap();
    let single = dir.path().join("single");
    ok(&["sweep", &s(&study), "--out", &s(&single), "--quiet"]);

    let out = dir.path().join("cluster");
    let printed =
        ok(&["slurm", &s(&study), "--shards", "4", "--out", &s(&out), "--cpus-per-task", "1", "--time", "00:10:00"]);
    let script = out.join("slurmy.sbatch");
    assert_eq!(printed.trim(), s(&script));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-3") && text.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\""), "{text}");
    assert!(text.contains("--threads \"${SLURM_CPUS_PER_TASK"), "{text}");

    let run = Command::new("sbatch").args(["--wait", &s(&script)]).output().expect("sbatch");
    assert!(
        run.status.success(),
        "the array failed: {}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    // The merge job depends on the array; wait for its output (bounded).
    let peaks = out.join("peaks.parquet");
    let t0 = Instant::now();
    while !peaks.exists() && t0.elapsed() < Duration::from_secs(180) {
        std::thread::sleep(Duration::from_millis(500));
    }
    let logs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("slurm-"))
        .map(|e| format!("{}:\n{}", e.path().display(), std::fs::read_to_string(e.path()).unwrap_or_default()))
        .collect();
    assert!(peaks.exists(), "the merge job did not write peaks.parquet within 180 s; logs:\n{}", logs.join("\n"));
    let (merged, _) = read_parquet(&peaks).unwrap();
    let (expected, _) = read_parquet(&single.join("peaks.parquet")).unwrap();
    assert_same(&merged, &expected, "the Slurm array's merge against the single run");
    for k in 0..4 {
        assert!(out.join(format!("shard-{k}-of-4.parquet")).exists());
    }

    // A re-submitted array resumes: the finished shards compute nothing.
    let again = Command::new("sbatch")
        .args(["--wait", "--export=ALL,WHEELFLAT_NO_MERGE_JOB=1", &s(&script)])
        .output()
        .expect("sbatch");
    assert!(again.status.success());
    let resumed_logs: String = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name().to_string_lossy().starts_with("slurm-") && !e.file_name().to_string_lossy().contains("merge")
        })
        .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
        .collect();
    assert!(resumed_logs.contains("0 computed"), "{resumed_logs}");

    // `--submit`: wheelflat submits the array and the dependent merge itself, and prints both ids.
    let submitted = dir.path().join("submitted");
    let text = ok(&["slurm", &s(&study), "--shards", "3", "--out", &s(&submitted), "--submit"]);
    assert!(text.contains("submitted array job") && text.contains("merge job"), "{text}");
    let peaks = submitted.join("peaks.parquet");
    let t0 = Instant::now();
    while !peaks.exists() && t0.elapsed() < Duration::from_secs(180) {
        std::thread::sleep(Duration::from_millis(500));
    }
    assert!(peaks.exists(), "the --submit merge did not write peaks.parquet within 180 s");
    let (merged, _) = read_parquet(&peaks).unwrap();
    assert_same(&merged, &expected, "the Slurm array's merge against the single run");
}
