//! The one job runner that sweeps and limit studies share: an output folder locked for one
//! writer, checkpoints of the chunks computed, and resumption from them.
//!
//! A job ([`Job::open`]) checks that its folder is writable, takes the lock of its output
//! ([`crate::lock`]) before it touches the folder, removes what a killed run left at temporary
//! names, and then either finds its output finished (`--resume` after a complete run: nothing to
//! compute), continues from the checkpoints of an interrupted run of the same study (its
//! manifest must be this run's, word for word, or resuming is refused saying what changed), or
//! starts afresh with a new manifest. The run saves its chunks as checkpoint parts ([`Parts`]) as
//! they come, and once its output is in place retires the parts in one atomic step
//! ([`Job::retire`]). The lock is held until the job is dropped, so the files written after the
//! table (charts, dataset) are under it too.
//!
//! What a job computes is the caller's: a sweep's rows ([`crate::sweep`]), a limit study's
//! searches ([`crate::limit`]). A caller (the Python binding) watches and stops a run through its
//! [`Control`]: a progress callback, and a cancel flag looked at before each point. A cancelled
//! run saves the chunks it finished and ends with [`SweepError::Cancelled`], leaving its folder
//! as a killed run leaves it: the manifest and the parts, which `--resume` continues. Tests make a job stop, fail or wait at a chosen part with
//! `WHEELFLAT_FAULT` ([`fault`]).

pub mod chunks;
pub mod fault;
pub mod parts;

pub use chunks::{chunk_points, chunks, shard_chunks, Shard};
pub use parts::{Parts, PART_POINTS};

use crate::atomic;
use crate::error::{io_err, SweepError};
use crate::lock::OutputLock;
use crate::study::Study;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How a caller watches and stops a run (none of it by default: what the binary does).
#[derive(Clone, Copy, Default)]
pub struct Control<'a> {
    /// Called from the workers after each point as `(done, total)`: the points (a limit study's
    /// combinations) of this run's share finished so far, those of the checkpoints included.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Set by the caller to stop the run: the workers look at it before each point, an unfinished
    /// chunk is dropped, the finished ones are saved, and the run ends with
    /// [`SweepError::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
}

impl std::fmt::Debug for Control<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("progress", &self.progress.is_some())
            .field("cancel", &self.cancel.map(|c| c.load(Ordering::Relaxed)))
            .finish()
    }
}

impl Control<'_> {
    /// Whether the caller has asked the run to stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// A run's count of finished points, told to its [`Control`] and to its progress bar.
pub(crate) struct Tally<'a> {
    control: Control<'a>,
    done: AtomicUsize,
    total: usize,
    bar: Option<indicatif::ProgressBar>,
}

impl<'a> Tally<'a> {
    /// `done` of `total` points already finished; a bar on stderr labelled `label` if one is given.
    pub(crate) fn new(control: Control<'a>, done: usize, total: usize, label: Option<&str>) -> Tally<'a> {
        let bar = label.map(|label| {
            let bar = indicatif::ProgressBar::new(total as u64);
            let template = format!("{{bar:40}} {{pos}}/{{len}} {label}  {{per_sec}}  ETA {{eta}}");
            bar.set_style(indicatif::ProgressStyle::with_template(&template).expect("template"));
            bar.set_position(done as u64);
            bar
        });
        if let Some(report) = control.progress {
            report(done, total);
        }
        Tally { control, done: AtomicUsize::new(done), total, bar }
    }

    /// Whether the caller has asked the run to stop (looked at before each point).
    pub(crate) fn cancelled(&self) -> bool {
        self.control.cancelled()
    }

    /// One more point finished.
    pub(crate) fn one_done(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
        }
        if let Some(report) = self.control.progress {
            report(done, self.total);
        }
    }
}

impl Drop for Tally<'_> {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// What a job is, for [`Job::open`].
#[derive(Debug, Clone)]
pub struct JobSpec<'a> {
    /// The output folder.
    pub dir: &'a Path,
    /// The output's file name in it (`peaks.parquet`, `shard-K-of-N.parquet`, `limits.parquet`):
    /// also the name of its lock.
    pub output: String,
    /// The checkpoint folder's name in it.
    pub parts: String,
    /// What the checkpoints belong to ([`manifest`]).
    pub manifest: Value,
    /// Continue from the checkpoints of an interrupted run, or accept a finished output.
    pub resume: bool,
    /// What the job is called in messages (`sweep`, `limit study`).
    pub what: &'static str,
}

/// How an opened job starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// `--resume` on a finished output: nothing to compute (the caller checks that the output is
    /// of this study and engine, [`check_same_run`]).
    Finished,
    /// Compute what the checkpoint folder does not hold yet (all of it on a fresh start).
    Run,
}

/// An opened job: its output's lock held, its checkpoint folder ready.
#[derive(Debug)]
pub struct Job {
    _lock: OutputLock,
    output: PathBuf,
    parts_dir: PathBuf,
}

/// The checkpoint manifest of a study, or of one shard of it: what the parts belong to.
///
/// A study that names files has them too, with their contents' hashes (`files`): checkpoints of
/// an edited file are not resumed as the old one's.
pub fn manifest(study: &Study, shard: Option<Shard>) -> Value {
    let mut m = json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "points": study.count(),
        "chunk_points": chunk_points(study.count()),
        "shard": shard.map(|s| json!([s.index, s.count])),
    });
    if !study.files.is_empty() {
        m["files"] = study.files_json();
    }
    m
}

/// A JSON value as its text, in its own key order (which `Value`'s `==` ignores).
fn as_text(v: &Value) -> String {
    v.to_string()
}

/// Says what differs between a saved manifest and the current one.
fn manifest_difference(saved: &Value, now: &Value) -> Option<String> {
    // Compared as text: key order matters (the grid's order is the order of the points), and
    // serde_json's maps compare equal whatever their order.
    if as_text(saved) == as_text(now) {
        return None;
    }
    let mut what = Vec::new();
    for key in ["engine_version", "points", "chunk_points", "shard", "files"] {
        if saved.get(key) != now.get(key) {
            let shown = |v: Option<&Value>| v.map_or("absent".to_string(), Value::to_string);
            let what_key = if key == "files" { "files (their contents' hashes)" } else { key };
            what.push(format!("{what_key}: was {}, now {}", shown(saved.get(key)), shown(now.get(key))));
        }
    }
    let (a, b) = (saved.get("study").cloned().unwrap_or(Value::Null), now["study"].clone());
    if as_text(&a) != as_text(&b) {
        let keys: std::collections::BTreeSet<String> =
            a.as_object().into_iter().chain(b.as_object()).flat_map(|m| m.keys().cloned()).collect();
        for k in keys {
            let (x, y) = (a.get(&k).map(Value::to_string), b.get(&k).map(Value::to_string));
            if x != y {
                let order = if a.get(&k) == b.get(&k) { " (the same entries in another order)" } else { "" };
                what.push(format!(
                    "study `{k}`{order}: was {}, now {}",
                    x.unwrap_or_else(|| "absent".into()),
                    y.unwrap_or_else(|| "absent".into())
                ));
            }
        }
    }
    if what.is_empty() {
        what.push("the manifest differs".into());
    }
    Some(what.join("; "))
}

/// Refuses to resume from a finished output whose metadata `found` is of another study or engine
/// version than `expected`.
pub fn check_same_run(
    output: &Path,
    found: &[(String, String)],
    expected: &[(String, String)],
) -> Result<(), SweepError> {
    for key in ["wheelflat.study", "wheelflat.engine_version", crate::study::FILES_METADATA_KEY] {
        let get = |m: &[(String, String)]| m.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        if get(found) != get(expected) {
            return Err(SweepError::Input(format!(
                "cannot resume: {} was written by another study, engine version or file content ({key} differs); delete it to start over",
                output.display()
            )));
        }
    }
    Ok(())
}

impl Job {
    /// Opens the job: see the module docs. Errors: a folder that cannot be written or a bad
    /// `WHEELFLAT_FAULT` (bad input), an output another run holds ([`crate::lock::LockError::Held`]),
    /// left-over checkpoints without `resume`, checkpoints of another study or engine.
    pub fn open(spec: &JobSpec) -> Result<(Job, Start), SweepError> {
        fault::Fault::from_env().map_err(SweepError::Input)?;
        let dir = spec.dir;
        atomic::check_writable(dir)
            .map_err(|e| SweepError::Input(format!("output folder {} is not writable: {e}", dir.display())))?;
        let lock = OutputLock::acquire(dir, &spec.output)?;
        let job = Job { _lock: lock, output: dir.join(&spec.output), parts_dir: dir.join(&spec.parts) };
        let (output, parts_dir) = (&job.output, &job.parts_dir);
        let manifest_path = parts_dir.join("manifest.json");
        // Checkpoint folders retired by a run killed while deleting them.
        atomic::remove_stale_temps(parts_dir);
        // What a run killed while writing the output left behind.
        atomic::remove_stale_temps(output);
        if spec.resume && output.exists() && !manifest_path.exists() {
            return Ok((job, Start::Finished));
        }
        if manifest_path.exists() {
            if !spec.resume {
                return Err(SweepError::Input(format!(
                    "{} holds checkpoints of an unfinished {}: run again with --resume to continue it, or delete that folder to start over",
                    parts_dir.display(),
                    spec.what
                )));
            }
            let text = std::fs::read_to_string(&manifest_path).map_err(io_err(&manifest_path))?;
            let saved: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
            if let Some(diff) = manifest_difference(&saved, &spec.manifest) {
                return Err(SweepError::Input(format!(
                    "cannot resume: the study has changed since the checkpoints in {} were written ({diff}); delete that folder to start over",
                    parts_dir.display()
                )));
            }
        } else {
            // A fresh start: parts without a manifest cannot be trusted to belong to this study.
            if parts_dir.exists() {
                std::fs::remove_dir_all(parts_dir).map_err(io_err(parts_dir))?;
            }
            std::fs::create_dir_all(parts_dir).map_err(io_err(parts_dir))?;
            let text = serde_json::to_string_pretty(&spec.manifest).expect("json");
            atomic::write_atomic(&manifest_path, text.as_bytes()).map_err(io_err(&manifest_path))?;
        }
        Ok((job, Start::Run))
    }

    /// The output file.
    pub fn output(&self) -> &Path {
        &self.output
    }

    /// The checkpoint folder.
    pub fn parts_dir(&self) -> &Path {
        &self.parts_dir
    }

    /// Retires the checkpoints once the output is in place: in one atomic step (a rename), then
    /// deleted; a kill in between leaves only a temporary folder, which the next run removes.
    pub fn retire(&self) -> Result<(), SweepError> {
        if !self.parts_dir.exists() {
            return Ok(());
        }
        let retired = atomic::temp_path(&self.parts_dir);
        std::fs::rename(&self.parts_dir, &retired).map_err(io_err(&self.parts_dir))?;
        std::fs::remove_dir_all(&retired).map_err(io_err(&retired))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(text: &str) -> Study {
        Study::from_json_str(text).unwrap()
    }

    /// A fresh job writes its manifest; a second one without `resume` is refused (the left-over
    /// checkpoints named), with `resume` and another study is refused saying what changed, and
    /// with `resume` and the same study continues. Once the output is in place and the parts
    /// retired, `resume` finds it finished. Each job holds the output's lock while it lives.
    #[test]
    fn a_job_starts_continues_refuses_and_finishes() {
        let dir = tempfile::tempdir().unwrap();
        let a = study(r#"{"name": "a", "grid": {"speed_m_s": [10, 20]}}"#);
        let b = study(r#"{"name": "a", "grid": {"speed_m_s": [10, 30]}}"#);
        let spec = |s: &Study, resume: bool| JobSpec {
            dir: dir.path(),
            output: "out.parquet".into(),
            parts: "out.parts".into(),
            manifest: manifest(s, None),
            resume,
            what: "test job",
        };
        let (job, start) = Job::open(&spec(&a, false)).unwrap();
        assert_eq!(start, Start::Run);
        assert!(job.parts_dir().join("manifest.json").exists());
        // Held: a second opening while the first lives is refused as bad input.
        let held = Job::open(&spec(&a, true)).unwrap_err();
        assert!(held.is_input_error() && held.to_string().contains("out.parquet"), "{held}");
        drop(job);
        let fresh = Job::open(&spec(&a, false)).unwrap_err().to_string();
        assert!(fresh.contains("unfinished test job") && fresh.contains("--resume"), "{fresh}");
        let changed = Job::open(&spec(&b, true)).unwrap_err().to_string();
        assert!(changed.contains("has changed") && changed.contains("study `grid`"), "{changed}");
        let (job, start) = Job::open(&spec(&a, true)).unwrap();
        assert_eq!(start, Start::Run);
        std::fs::write(job.output(), b"done").unwrap();
        job.retire().unwrap();
        assert!(!job.parts_dir().exists());
        drop(job);
        let (_job, start) = Job::open(&spec(&a, true)).unwrap();
        assert_eq!(start, Start::Finished);
    }
}
