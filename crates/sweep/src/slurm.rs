//! Scale-out on Slurm: the job-array script that runs a study one shard per task and then merges
//! it, and its submission.

use crate::error::{io_err, SweepError};
use crate::study::Study;
use std::path::{Path, PathBuf};

/// A study's Slurm job: what `wheelflat slurm` is asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmJob {
    /// Number of shards (array tasks), at least 1.
    pub shards: usize,
    /// Slurm partition.
    pub partition: Option<String>,
    /// Time limit per task, in Slurm's format (e.g. 01:00:00).
    pub time: Option<String>,
    /// CPUs per task, at least 1.
    pub cpus_per_task: usize,
}

/// The ids of a submitted job.
#[derive(Debug, Clone, PartialEq)]
pub struct Submitted {
    /// The job array's id.
    pub array: String,
    /// The dependent merge job's id.
    pub merge: String,
}

/// `s` as one shell word: single-quoted, with each `'` written as `'\''`.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `path` as Slurm's file-name patterns take it: each `%` written `%%` (`%A`, `%a`, `%j` are
/// Slurm's own).
fn slurm_literal(path: &Path) -> String {
    path.display().to_string().replace('%', "%%")
}

/// Refuses an output folder that an `#SBATCH` line cannot hold: sbatch reads a double-quoted
/// argument, which holds spaces but neither `"` nor a line break.
fn check_sbatch_path(dir: &Path) -> Result<(), SweepError> {
    let text = dir.display().to_string();
    if text.contains(['"', '\n', '\r']) {
        return Err(SweepError::Input(format!(
            "output folder {text:?}: a Slurm job's output folder cannot hold a double quote or a line break (sbatch reads it in double quotes)"
        )));
    }
    Ok(())
}

impl SlurmJob {
    /// Checks the job's settings: they go into a shell script, so partition and time are limited
    /// to letters, digits and `- _ : . ,`.
    pub fn check(&self) -> Result<(), SweepError> {
        for (flag, value) in [("--partition", &self.partition), ("--time", &self.time)] {
            if let Some(v) = value {
                if v.is_empty() || !v.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.,".contains(c)) {
                    return Err(SweepError::Input(format!("{flag} {v:?}: letters, digits and - _ : . , only")));
                }
            }
        }
        if self.shards == 0 {
            return Err(SweepError::Input("--shards 0: expected at least 1".into()));
        }
        if self.cpus_per_task == 0 {
            return Err(SweepError::Input("--cpus-per-task 0: expected at least 1".into()));
        }
        Ok(())
    }

    /// The batch script: a job array `--array=0-(N-1)`, each task running `exe sweep STUDY --shard
    /// $SLURM_ARRAY_TASK_ID/N --resume` into `dir`; task 0 submits the merge as a dependent job.
    /// `exe`, `study_file` and `dir` should be absolute: the tasks run elsewhere.
    pub fn script(&self, study: &Study, exe: &Path, study_file: &Path, dir: &Path) -> String {
        let q = |p: &Path| shell_quote(&p.display().to_string());
        let (shards, cpus) = (self.shards, self.cpus_per_task);
        let mut s = String::from("#!/bin/bash\n");
        s += &format!("#SBATCH --job-name=wheelflat-{}\n", study.name);
        s += &format!("#SBATCH --array=0-{}\n", shards - 1);
        s += &format!("#SBATCH --cpus-per-task={cpus}\n");
        if let Some(p) = &self.partition {
            s += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = &self.time {
            s += &format!("#SBATCH --time={t}\n");
        }
        // Double-quoted: sbatch splits an #SBATCH line at spaces outside quotes.
        s += &format!("#SBATCH --output=\"{}/slurm-%A_%a.out\"\n", slurm_literal(dir));
        s += "# One shard of the study per array task. --resume makes a re-submitted array finish only\n";
        s += "# the shards (and chunks) that did not complete. Task 0 submits the merge, to run after\n";
        s += "# every task has succeeded (unless WHEELFLAT_NO_MERGE_JOB is set: `wheelflat slurm --submit`\n";
        s += "# submits the merge itself).\nset -euo pipefail\n";
        s += &format!("exe={}\nstudy={}\nout={}\n", q(exe), q(study_file), q(dir));
        s += "if [ \"${SLURM_ARRAY_TASK_ID}\" = \"0\" ] && [ -z \"${WHEELFLAT_NO_MERGE_JOB:-}\" ]; then\n";
        s += &format!(
            "  sbatch --parsable --dependency=afterok:${{SLURM_ARRAY_JOB_ID}} --kill-on-invalid-dep=yes --job-name=wheelflat-{}-merge \\\n    --output=\"${{out//%/%%}}/slurm-merge-%j.out\"{} --wrap \"$(printf '%q merge %q' \"$exe\" \"$out\")\" > \"$out/merge-job-id\"\n",
            study.name,
            self.partition.as_ref().map(|p| format!(" --partition={p}")).unwrap_or_default()
        );
        s += "fi\n";
        s += &format!(
            "\"$exe\" sweep \"$study\" --out \"$out\" --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" --threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" --quiet --resume\n"
        );
        s
    }

    /// Writes the [`SlurmJob::script`] as `<study name>.sbatch` in the folder `into` (atomically)
    /// and returns its path.
    pub fn write_script(
        &self,
        into: &Path,
        study: &Study,
        exe: &Path,
        study_file: &Path,
        dir: &Path,
    ) -> Result<PathBuf, SweepError> {
        check_sbatch_path(dir)?;
        let path = into.join(format!("{}.sbatch", study.name));
        crate::atomic::write_atomic(&path, self.script(study, exe, study_file, dir).as_bytes())
            .map_err(io_err(&path))?;
        Ok(path)
    }

    /// Submits the array of `script` with `sbatch` (telling task 0 not to submit the merge), then
    /// the merge of `dir` by `exe` as a job that depends on the array's success.
    pub fn submit(&self, script: &Path, exe: &Path, dir: &Path) -> Result<Submitted, SweepError> {
        let run = |args: &[&str]| -> Result<String, SweepError> {
            let out = std::process::Command::new("sbatch")
                .args(args)
                .output()
                .map_err(|e| SweepError::Run(format!("cannot run sbatch: {e}")))?;
            if !out.status.success() {
                return Err(SweepError::Run(format!("sbatch failed: {}", String::from_utf8_lossy(&out.stderr).trim())));
            }
            Ok(String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or("").to_string())
        };
        let script_s = script.display().to_string();
        let array = run(&["--parsable", "--export=ALL,WHEELFLAT_NO_MERGE_JOB=1", &script_s])?;
        let wrap =
            format!("{} merge {}", shell_quote(&exe.display().to_string()), shell_quote(&dir.display().to_string()));
        let dep = format!("--dependency=afterok:{array}");
        let log = format!("--output={}/slurm-merge-%j.out", slurm_literal(dir));
        let mut args = vec!["--parsable", &dep, "--kill-on-invalid-dep=yes", &log];
        let part = self.partition.as_ref().map(|p| format!("--partition={p}"));
        if let Some(p) = &part {
            args.push(p);
        }
        args.extend(["--wrap", &wrap]);
        let merge = run(&args)?;
        Ok(Submitted { array, merge })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> Study {
        Study::from_json_str(r#"{"name": "s", "grid": {"speed_m_s": [10, 20]}}"#).unwrap()
    }

    #[test]
    fn the_script_runs_one_shard_per_task_and_task_0_submits_the_merge() {
        let job =
            SlurmJob { shards: 4, partition: Some("short".into()), time: Some("01:00:00".into()), cpus_per_task: 2 };
        job.check().unwrap();
        let s = job.script(&study(), Path::new("/opt/wf"), Path::new("/data/it's.json"), Path::new("/out"));
        for line in [
            "#SBATCH --array=0-3",
            "#SBATCH --cpus-per-task=2",
            "#SBATCH --partition=short",
            "#SBATCH --time=01:00:00",
            "#SBATCH --output=\"/out/slurm-%A_%a.out\"",
            r"study='/data/it'\''s.json'",
            "--dependency=afterok:${SLURM_ARRAY_JOB_ID}",
            "--shard \"${SLURM_ARRAY_TASK_ID}/4\" --threads \"${SLURM_CPUS_PER_TASK:-2}\" --quiet --resume",
        ] {
            assert!(s.contains(line), "{line} missing from\n{s}");
        }
    }

    /// The `#SBATCH` line's arguments as sbatch reads them: split at blanks outside double quotes,
    /// the quotes removed.
    fn sbatch_words(line: &str) -> Vec<String> {
        let (mut words, mut word, mut quoted) = (Vec::new(), String::new(), false);
        for c in line.trim_start_matches("#SBATCH").trim().chars() {
            match c {
                '"' => quoted = !quoted,
                ' ' | '\t' if !quoted => words.extend((!word.is_empty()).then(|| std::mem::take(&mut word))),
                c => word.push(c),
            }
        }
        words.extend((!word.is_empty()).then_some(word));
        words
    }

    /// An output folder with a space (and a `%`, Slurm's pattern character) is one argument of
    /// `#SBATCH --output`, the folder as it is; the shell part quotes it as one word too.
    #[test]
    fn a_folder_with_a_space_is_one_output_argument() {
        let job = SlurmJob { shards: 2, partition: None, time: None, cpus_per_task: 1 };
        let dir = Path::new("/data/my results/50% run");
        let s = job.script(&study(), Path::new("/opt/wf"), Path::new("/data/s.json"), dir);
        let line = s.lines().find(|l| l.starts_with("#SBATCH --output=")).unwrap();
        assert_eq!(sbatch_words(line), vec!["--output=/data/my results/50%% run/slurm-%A_%a.out".to_string()]);
        assert!(s.contains("out='/data/my results/50% run'"), "{s}");
        assert!(s.contains("--output=\"${out//%/%%}/slurm-merge-%j.out\""), "{s}");
        // A folder an #SBATCH line cannot hold is refused, naming it.
        let tmp = tempfile::tempdir().unwrap();
        let bad = Path::new("/data/a\"b");
        let e = job.write_script(tmp.path(), &study(), Path::new("/opt/wf"), Path::new("/s.json"), bad).unwrap_err();
        assert!(matches!(&e, SweepError::Input(m) if m.contains("a\\\"b") && m.contains("double quote")), "{e}");
    }

    #[test]
    fn settings_that_would_break_the_script_are_refused() {
        let ok = SlurmJob { shards: 1, partition: None, time: None, cpus_per_task: 1 };
        ok.check().unwrap();
        for bad in [
            SlurmJob { shards: 0, ..ok.clone() },
            SlurmJob { cpus_per_task: 0, ..ok.clone() },
            SlurmJob { partition: Some("a;rm".into()), ..ok.clone() },
            SlurmJob { time: Some(String::new()), ..ok.clone() },
        ] {
            assert!(matches!(bad.check(), Err(SweepError::Input(_))), "{bad:?}");
        }
    }
}
