//! Scale-out: merging shard files, and the Slurm job-array script.

use crate::cli::{finish_outputs, load_study, InputError};
use anyhow::{Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{metadata, OutputWriter, POINT_COLUMN};
use wheelflat_sweep::table::{read_parquet, Table};

/// `s` as one shell word: single-quoted, with each `'` written as `'\''`.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn meta_get<'a>(meta: &'a [(String, String)], key: &str) -> Option<&'a str> {
    meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// `wheelflat merge DIR`: checks that the shard files cover every point exactly once, for one
/// study and engine version, and writes the peaks.parquet a single-machine run would have written.
pub fn merge(dir: &Path) -> Result<()> {
    let mut shards: Vec<(usize, usize, PathBuf)> = Vec::new();
    let entries =
        std::fs::read_dir(dir).map_err(|e| InputError(format!("{}: cannot read the folder: {e}", dir.display())))?;
    for entry in entries {
        let path = entry?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let parsed = name
            .strip_prefix("shard-")
            .and_then(|r| r.strip_suffix(".parquet"))
            .and_then(|r| r.split_once("-of-"))
            .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        if let Some((k, n)) = parsed {
            shards.push((k, n, path));
        }
    }
    if shards.is_empty() {
        return Err(InputError(format!("{}: no shard-K-of-N.parquet files to merge", dir.display())).into());
    }
    let n = shards[0].1;
    if let Some((_, other, _)) = shards.iter().find(|s| s.1 != n) {
        return Err(
            InputError(format!("{}: shard files of different shard counts ({n} and {other})", dir.display())).into()
        );
    }
    let missing: Vec<String> =
        (0..n).filter(|k| !shards.iter().any(|s| s.0 == *k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        return Err(InputError(format!("{}: missing shards {} (of {n})", dir.display(), missing.join(", "))).into());
    }
    shards.sort();
    let mut all = Table::new();
    let mut reference: Option<Vec<(String, String)>> = None;
    for (k, _, path) in &shards {
        let (table, meta) = read_parquet(path)?;
        if let Some(r) = &reference {
            for key in ["wheelflat.study", "wheelflat.engine_version"] {
                if meta_get(&meta, key) != meta_get(r, key) {
                    return Err(
                        InputError(format!("{}: shard {k} has another {key} than shard 0", path.display())).into()
                    );
                }
            }
        } else {
            reference = Some(meta.clone());
        }
        all.append(&table)?;
    }
    let meta = reference.expect("at least one shard");
    let version = meta_get(&meta, "wheelflat.engine_version").unwrap_or("unknown");
    if version != wheelflat_core::VERSION {
        return Err(InputError(format!(
            "{}: the shards were computed by engine version {version}, this is {}: merge them with that version",
            dir.display(),
            wheelflat_core::VERSION
        ))
        .into());
    }
    let study_json: Value = serde_json::from_str(meta_get(&meta, "wheelflat.study").unwrap_or("null"))?;
    let study =
        Study::from_json(study_json).map_err(|e| InputError(format!("{}: the shards' study: {e}", dir.display())))?;
    let index = all.f64s(POINT_COLUMN).context("no point column")?;
    let count = study.count();
    let mut row_of = vec![usize::MAX; count];
    for (r, &i) in index.iter().enumerate() {
        let i = i as usize;
        if i >= count {
            return Err(
                InputError(format!("{}: point {i} is outside the study's {count} points", dir.display())).into()
            );
        }
        if row_of[i] != usize::MAX {
            return Err(InputError(format!("{}: point {i} appears in more than one shard", dir.display())).into());
        }
        row_of[i] = r;
    }
    if let Some(i) = row_of.iter().position(|&r| r == usize::MAX) {
        return Err(InputError(format!("{}: point {i} is in no shard", dir.display())).into());
    }
    let sorted = all.take(&row_of);
    let output = dir.join("peaks.parquet");
    let mut writer = OutputWriter::create(&output, &metadata(&study))?;
    // Every chunk of the grid in order, gathered into row groups as a single-machine run does.
    for chunk in wheelflat_sweep::sweep::chunks(count) {
        writer.push(sorted.take(&chunk.collect::<Vec<_>>()))?;
    }
    writer.finish()?;
    finish_outputs(&study, dir)?;
    println!("merged {n} shards, {count} points: wrote {}", output.display());
    Ok(())
}

/// `wheelflat slurm`: writes DIR/<name>.sbatch, a job array with one shard per task, and with
/// `--submit` submits it and the dependent merge job.
pub fn slurm(
    study_path: &Path,
    shards: usize,
    partition: Option<String>,
    time: Option<String>,
    cpus: usize,
    out: Option<PathBuf>,
    submit: bool,
) -> Result<()> {
    let study = load_study(study_path)?;
    if study.limit.is_some() {
        let why = wheelflat_sweep::limit::refusal("slurm");
        return Err(InputError(format!("{}: {why}", study_path.display())).into());
    }
    // Every point is checked here, not on the cluster.
    study.check_points().map_err(|e| InputError(format!("{}: {e}", study_path.display())))?;
    for (flag, value) in [("--partition", &partition), ("--time", &time)] {
        if let Some(v) = value {
            if v.is_empty() || !v.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.,".contains(c)) {
                return Err(InputError(format!("{flag} {v:?}: letters, digits and - _ : . , only")).into());
            }
        }
    }
    if shards == 0 {
        return Err(InputError("--shards 0: expected at least 1".into()).into());
    }
    if cpus == 0 {
        return Err(InputError("--cpus-per-task 0: expected at least 1".into()).into());
    }
    let dir = out.unwrap_or_else(|| Path::new("results").join(&study.name));
    wheelflat_sweep::atomic::check_writable(&dir)
        .map_err(|e| InputError(format!("output folder {} is not writable: {e}", dir.display())))?;
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (exe, study_abs, dir_abs) = (std::env::current_exe()?, abs(study_path), abs(&dir));
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let mut s = String::from("#!/bin/bash\n");
    s += &format!("#SBATCH --job-name=wheelflat-{}\n", study.name);
    s += &format!("#SBATCH --array=0-{}\n", shards - 1);
    s += &format!("#SBATCH --cpus-per-task={cpus}\n");
    if let Some(p) = &partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &time {
        s += &format!("#SBATCH --time={t}\n");
    }
    s += &format!("#SBATCH --output={}/slurm-%A_%a.out\n", dir_abs.display());
    s += "# One shard of the study per array task. --resume makes a re-submitted array finish only\n";
    s += "# the shards (and chunks) that did not complete. Task 0 submits the merge, to run after\n";
    s += "# every task has succeeded (unless WHEELFLAT_NO_MERGE_JOB is set: `wheelflat slurm --submit`\n";
    s += "# submits the merge itself).\nset -euo pipefail\n";
    s += &format!("exe={}\nstudy={}\nout={}\n", q(&exe), q(&study_abs), q(&dir_abs));
    s += "if [ \"${SLURM_ARRAY_TASK_ID}\" = \"0\" ] && [ -z \"${WHEELFLAT_NO_MERGE_JOB:-}\" ]; then\n";
    s += &format!(
        "  sbatch --parsable --dependency=afterok:${{SLURM_ARRAY_JOB_ID}} --kill-on-invalid-dep=yes --job-name=wheelflat-{}-merge \\\n    --output=\"$out/slurm-merge-%j.out\"{} --wrap \"$(printf '%q merge %q' \"$exe\" \"$out\")\" > \"$out/merge-job-id\"\n",
        study.name,
        partition.as_ref().map(|p| format!(" --partition={p}")).unwrap_or_default()
    );
    s += "fi\n";
    s += &format!(
        "\"$exe\" sweep \"$study\" --out \"$out\" --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" --threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" --quiet --resume\n"
    );
    let script = dir.join(format!("{}.sbatch", study.name));
    wheelflat_sweep::atomic::write_atomic(&script, s.as_bytes())?;
    println!("{}", script.display());
    if submit {
        let run = |args: &[&str]| -> Result<String> {
            let out = std::process::Command::new("sbatch").args(args).output().context("cannot run sbatch")?;
            if !out.status.success() {
                anyhow::bail!("sbatch failed: {}", String::from_utf8_lossy(&out.stderr).trim());
            }
            Ok(String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or("").to_string())
        };
        let script_s = script.display().to_string();
        let array = run(&["--parsable", "--export=ALL,WHEELFLAT_NO_MERGE_JOB=1", &script_s])?;
        let wrap = format!(
            "{} merge {}",
            shell_quote(&exe.display().to_string()),
            shell_quote(&dir_abs.display().to_string())
        );
        let dep = format!("--dependency=afterok:{array}");
        let log = format!("--output={}/slurm-merge-%j.out", dir_abs.display());
        let mut args = vec!["--parsable", &dep, "--kill-on-invalid-dep=yes", &log];
        let part = partition.map(|p| format!("--partition={p}"));
        if let Some(p) = &part {
            args.push(p);
        }
        args.extend(["--wrap", &wrap]);
        let merge = run(&args)?;
        println!("submitted array job {array} and merge job {merge}");
    }
    Ok(())
}
