//! The entry points a caller watches and stops ([`Control`]): the in-memory runs give the tables
//! the folder runs write, bit for bit; progress counts up to the total; a cancelled run ends with
//! [`SweepError::Cancelled`], leaves the checkpoints a killed run leaves (and no output), and a
//! resumed run finishes it to the bytes of an uninterrupted one.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use wheelflat_sweep::limit::{limit_table, run_limit_study, run_limit_study_with, LimitOptions};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{run_sweep, run_sweep_with, sweep_table, Control, SweepError, SweepOptions};
use wheelflat_sweep::table::{read_parquet, Column, Table};

/// A table's columns, the floats as their bits (NaN equal to NaN, 0.0 unequal to −0.0).
fn bits(table: &Table) -> Vec<(String, Vec<u64>, Vec<String>)> {
    let column = |name: String| match table.column(&name) {
        Some(Column::F64(v)) => (name, v.iter().map(|x| x.to_bits()).collect(), vec![]),
        Some(Column::Str(v)) => (name, vec![], v.clone()),
        None => (name, vec![], vec![]),
    };
    table.schema().into_iter().map(|(name, _)| column(name)).collect()
}

/// 14 short runs (2 loads × 7 speeds): one point per chunk.
const SWEEP: &str = r#"{"name": "control", "base": {"duration_s": 0.15, "first_flat_time_s": 0.05},
    "grid": {"static_load_n": [44000, 100000], "speed_m_s": {"start": 10, "stop": 40, "step": 5}}}"#;

/// 3 searches of the speed at which a short run's peak passes 200 kN.
const LIMIT: &str = r#"{"name": "control-limit", "base": {"duration_s": 0.15, "first_flat_time_s": 0.05,
        "flat_shape": "fresh"},
    "grid": {"flat_length_m": [0.04, 0.06, 0.08]},
    "limit": {"parameter": "speed_m_s", "from": 5, "to": 40, "resolution": 5, "tolerance": 1,
              "field": "peak_force_n", "threshold": 200000}}"#;

/// A cancel flag the progress callback sets once `at` points are done.
struct CancelAt {
    flag: AtomicBool,
    at: usize,
}

impl CancelAt {
    fn new(at: usize) -> CancelAt {
        CancelAt { flag: AtomicBool::new(false), at }
    }

    fn told(&self, done: usize) {
        if done == self.at {
            self.flag.store(true, Ordering::Relaxed);
        }
    }
}

/// Runs `run` on one thread, cancelled once `at` points are done: it must end cancelled.
fn cancelled_at<T: Send + std::fmt::Debug>(at: usize, run: impl FnOnce(Control) -> Result<T, SweepError> + Send) {
    let stop = CancelAt::new(at);
    let told = |done: usize, _: usize| stop.told(done);
    let control = Control { progress: Some(&told), cancel: Some(&stop.flag) };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let stopped = pool.install(|| run(control)).unwrap_err();
    assert!(matches!(stopped, SweepError::Cancelled), "{stopped}");
    assert!(!stopped.is_input_error());
}

fn options(dir: &std::path::Path, resume: bool) -> SweepOptions {
    SweepOptions { out_dir: dir.to_path_buf(), progress: false, resume, shard: None }
}

#[test]
fn a_sweep_in_memory_is_the_folders_table_and_a_cancelled_one_resumes_to_its_bytes() {
    let study = Study::from_json_str(SWEEP).unwrap();
    let root = tempfile::tempdir().unwrap();
    let whole = root.path().join("whole");
    run_sweep(&study, &options(&whole, false)).unwrap();
    let (expected, _) = read_parquet(&whole.join("peaks.parquet")).unwrap();
    // In memory, watched: the same table, and the count reaches the total.
    let seen = Mutex::new(Vec::new());
    let told = |done: usize, total: usize| seen.lock().unwrap().push((done, total));
    let table = sweep_table(&study, Control { progress: Some(&told), cancel: None }).unwrap();
    assert_eq!(bits(&table), bits(&expected));
    let seen = seen.into_inner().unwrap();
    assert_eq!((seen[0], *seen.last().unwrap(), seen.len()), ((0, 14), (14, 14), 15));
    // Cancelled after 5 points on one thread: the 5 finished points are saved, nothing else.
    let cut = root.path().join("cut");
    cancelled_at(5, |control| run_sweep_with(&study, &options(&cut, false), control));
    assert!(cut.join("parts/manifest.json").exists() && !cut.join("peaks.parquet").exists());
    let parts: Vec<_> = std::fs::read_dir(cut.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    let saved: usize = parts.iter().map(|p| read_parquet(p).unwrap().0.rows()).sum();
    assert_eq!(saved, 5);
    // Without resume the checkpoints are refused, as a killed run's are; with it, the same bytes,
    // computing only the 9 points left.
    let refused = run_sweep(&study, &options(&cut, false)).unwrap_err();
    assert!(refused.to_string().contains("holds checkpoints of an unfinished sweep"), "{refused}");
    let resumed = run_sweep(&study, &options(&cut, true)).unwrap();
    assert_eq!(resumed.computed, 9);
    assert_eq!(std::fs::read(cut.join("peaks.parquet")).unwrap(), std::fs::read(whole.join("peaks.parquet")).unwrap());
    // Cancelled before it starts, in memory: nothing computed, the error says so.
    let cancelled = AtomicBool::new(true);
    let points = AtomicUsize::new(0);
    let count = |done: usize, _: usize| points.store(done, Ordering::Relaxed);
    let r = sweep_table(&study, Control { progress: Some(&count), cancel: Some(&cancelled) });
    assert!(matches!(r, Err(SweepError::Cancelled)));
    assert_eq!(points.load(Ordering::Relaxed), 0);
}

#[test]
fn a_limit_study_in_memory_is_the_folders_table_and_a_cancelled_one_resumes_to_its_bytes() {
    let study = Study::from_json_str(LIMIT).unwrap();
    let root = tempfile::tempdir().unwrap();
    let opts = |dir: &std::path::Path, resume| LimitOptions { out_dir: dir.to_path_buf(), resume, shard: None };
    let whole = root.path().join("whole");
    run_limit_study(&study, &opts(&whole, false)).unwrap();
    let (expected, _) = read_parquet(&whole.join("limits.parquet")).unwrap();
    assert_eq!(bits(&limit_table(&study, Control::default()).unwrap()), bits(&expected));
    // Cancelled after one combination on one thread: its part is saved, the table is not written.
    let cut = root.path().join("cut");
    cancelled_at(1, |control| run_limit_study_with(&study, &opts(&cut, false), control));
    assert!(cut.join("limits.parts/manifest.json").exists() && !cut.join("limits.parquet").exists());
    let resumed = run_limit_study(&study, &opts(&cut, true)).unwrap();
    assert_eq!(resumed.computed, 2);
    assert_eq!(
        std::fs::read(cut.join("limits.parquet")).unwrap(),
        std::fs::read(whole.join("limits.parquet")).unwrap()
    );
}
