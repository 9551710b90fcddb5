//! What a user meets when things go wrong around a run: a full disk (each cause said once, and a
//! resume that ends byte-identical), two writers on one output (the second refused at once), a
//! duplicate key in a case or a study (bad input, naming the key and its line).

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Output};

/// 300 points: ten checkpoint parts or so, and an output larger than a part.
const STUDY: &str = r#"{
  "name": "robust",
  "description": "a sweep for the robustness tests",
  "base": {"flat_passages": 4, "time_step_s": 4e-5},
  "grid": {
    "pad_stiffness_n_m2": [2e8, 4e8],
    "static_load_n": [44000, 100000],
    "speed_m_s": {"start": 3, "stop": 40, "step": 0.5}
  }
}"#;

/// Runs `wheelflat args` with files limited to `kib` KiB (`ulimit -f`, SIGXFSZ ignored), so that a
/// write past it fails with EFBIG as a full disk fails with ENOSPC.
fn wheelflat_limited(kib: u64, args: &[&str]) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("trap '' XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_wheelflat"))
        .args(args)
        .output()
        .expect("run bash")
}

fn write_study(dir: &Path) -> String {
    let path = dir.join("robust.json");
    std::fs::write(&path, STUDY).unwrap();
    s(&path)
}

/// A write that fails mid-sweep says so once: the file once, each cause once. Once the disk has
/// room again, `--resume` finishes from the checkpoints and writes the same bytes as a run that
/// never failed.
#[test]
fn a_failed_write_is_said_once_and_resume_after_it_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path());
    let whole = dir.path().join("whole");
    ok(&["sweep", &study, "--out", &s(&whole), "--quiet"]);
    let expected = std::fs::read(whole.join("peaks.parquet")).unwrap();
    // The checkpoint parts (32 points) fit in 40 KiB, the output (300 points, about 55 kB) does not.
    assert!(expected.len() > 45 << 10, "the output is {} bytes: make the study larger", expected.len());
    let out = dir.path().join("out");
    let failed = wheelflat_limited(40, &["sweep", &study, "--out", &s(&out), "--quiet"]);
    let msg = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(1), "{msg}");
    assert_eq!(msg.lines().count(), 1, "{msg}");
    assert_eq!(msg.matches("peaks.parquet").count(), 1, "the file named once: {msg}");
    assert_eq!(msg.matches("File too large").count(), 1, "the cause said once: {msg}");
    assert_eq!(msg.matches("os error").count(), 1, "{msg}");
    assert!(!out.join("peaks.parquet").exists());
    assert!(out.join("parts").exists(), "the computed points are kept as checkpoints");
    ok(&["sweep", &study, "--out", &s(&out), "--quiet", "--resume"]);
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), expected);
}

/// Starts `wheelflat args` with `WHEELFLAT_FAULT=hold-after-part=1`: it holds after its first
/// checkpoint part, certainly still running, until its standard input is closed. Returns once it
/// says so.
fn start_held(args: &[&str]) -> (std::process::Child, std::io::BufReader<std::process::ChildStderr>) {
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_wheelflat"))
        .env("WHEELFLAT_FAULT", "hold-after-part=1")
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "wheelflat: fault: holding after part 1", "the first run did not hold");
    (child, stderr)
}

/// A second writer on a running sweep's output (a requeued Slurm task, a second `--resume`) is
/// refused at once, exit 2, naming the folder and the first one's PID; the first runs on untouched
/// and writes what a lone run writes. Shards share a folder: each locks its own output.
#[test]
fn a_second_writer_is_refused_at_once_and_the_first_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path());
    let whole = dir.path().join("whole");
    ok(&["sweep", &study, "--out", &s(&whole), "--quiet", "--threads", "1"]);
    let expected = std::fs::read(whole.join("peaks.parquet")).unwrap();

    let out = dir.path().join("out");
    // The first run holds after its first part (fault injection): it is running, its lock held.
    let (mut first, mut stderr) = start_held(&["sweep", &study, "--out", &s(&out), "--quiet", "--threads", "1"]);
    let pid = first.id().to_string();
    assert_eq!(std::fs::read_to_string(out.join(".lock-peaks")).unwrap().trim(), pid);
    let second = wheelflat(&["sweep", &study, "--out", &s(&out), "--quiet", "--resume"]);
    let msg = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{msg}");
    assert!(msg.contains(&s(&out)) && msg.contains(&format!("PID {pid}")), "{msg}");
    assert!(first.try_wait().unwrap().is_none(), "the first still holds");
    drop(first.stdin.take()); // let it go on
    let status = first.wait().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    assert!(status.success(), "{rest}");
    assert_eq!(std::fs::read(out.join("peaks.parquet")).unwrap(), expected);

    // Shards run side by side into one folder; a merge beside a run holding peaks.parquet's lock
    // (here this test's own) is refused, naming this PID.
    let shared = dir.path().join("shared");
    let both: Vec<_> = ["0/2", "1/2"]
        .iter()
        .map(|k| {
            Command::new(env!("CARGO_BIN_EXE_wheelflat"))
                .args(["sweep", &study, "--out", &s(&shared), "--quiet", "--threads", "1", "--shard", k])
                .spawn()
                .unwrap()
        })
        .collect();
    for mut child in both {
        assert!(child.wait().unwrap().success());
    }
    let held = wheelflat_sweep::lock::OutputLock::acquire(&shared, "peaks.parquet").unwrap();
    let refused = wheelflat(&["merge", &s(&shared)]);
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{msg}");
    assert!(msg.contains(&format!("PID {}", std::process::id())), "{msg}");
    drop(held);
    ok(&["merge", &s(&shared)]);
    assert_eq!(std::fs::read(shared.join("peaks.parquet")).unwrap(), expected);
}

/// `{"speed_m_s": 10, "speed_m_s": 20}` is bad input, not a run at 20 m/s: exit 2, naming the file,
/// the key and its line, with nothing written. In a study, at any depth, the same.
#[test]
fn a_duplicate_key_in_a_case_or_a_study_is_bad_input_naming_the_key_and_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("twice.json");
    std::fs::write(&case, "{\n  \"speed_m_s\": 10,\n  \"flat_passages\": 2,\n  \"speed_m_s\": 20\n}\n").unwrap();
    let out = dir.path().join("case-out");
    let r = wheelflat(&["simulate", &s(&case), "--out", &s(&out)]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{msg}");
    assert!(msg.contains("twice.json") && msg.contains("duplicate key `speed_m_s` at line 4"), "{msg}");
    assert!(std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0) == 0, "nothing written");

    let study = dir.path().join("twice-study.json");
    let text = STUDY.replace(
        r#""static_load_n": [44000, 100000],"#,
        r#""static_load_n": [44000, 100000],
    "pad_stiffness_n_m2": [3e8],"#,
    );
    std::fs::write(&study, &text).unwrap();
    let line = text.lines().position(|l| l.contains("[3e8]")).unwrap() + 1;
    let out = dir.path().join("study-out");
    let r = wheelflat(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{msg}");
    assert!(msg.contains(&format!("duplicate key `pad_stiffness_n_m2` at line {line}")), "{msg}");
    assert!(!out.exists(), "nothing written");
    // `slurm` reads the study the same way.
    let r = wheelflat(&["slurm", &s(&study), "--shards", "2", "--out", &s(&out)]);
    assert_eq!(r.status.code(), Some(2));
}

/// A plan that panics while the sweep builds its plans ahead (in parallel, before any point) does
/// not end the sweep: the points that need it build it again in their own solve, so every point
/// is computed and the output is the same bytes as a run without the fault.
#[test]
fn a_panic_while_plans_are_built_ahead_ends_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path());
    let whole = dir.path().join("whole");
    ok(&["sweep", &study, "--out", &s(&whole), "--quiet"]);
    let hit = dir.path().join("hit");
    let run = faulted("panic-preparing-plan=3", &["sweep", &study, "--out", &s(&hit), "--quiet"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("injected panic preparing plan 3"), "the fault fired: {stderr}");
    let read = |d: &Path| std::fs::read(d.join("peaks.parquet")).unwrap();
    assert_eq!(read(&hit), read(&whole), "the same bytes");
}
