//! Part 5 of the bench: the bundled limit study `studies/speed-limits.json` through
//! `wheelflat_sweep::limit::run_limit_study` in a rayon pool of 1 and of 2 threads (interleaved,
//! each into a fresh temporary folder, median of [`REPS_LIMITS`], 1 with `--quick`), and the runs
//! its searches took against a plain grid at the scan's resolution (every combination at every
//! scan value).

use crate::Report;
use serde_json::json;
use std::path::Path;
use std::time::Instant;
use wheelflat_sweep::limit::{run_limit_study, LimitOptions};

/// Repetitions of each thread count (each run is a few seconds).
const REPS_LIMITS: usize = 3;

/// Times `speed-limits` at 1 and 2 threads (the first two pools) and records the run counts.
pub fn bench_limits(
    r: &mut Report,
    pools: &[(&str, rayon::ThreadPool)],
    root: &Path,
    tmp: &Path,
    quick: bool,
) -> Result<(), String> {
    let study = crate::bundled_study(root, "speed-limits")?;
    let reps = if quick { 1 } else { REPS_LIMITS };
    let mut times: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut runs = (0, 0, 0);
    for rep in 0..reps {
        for (slot, (threads, pool)) in pools.iter().take(2).enumerate() {
            let out_dir = tmp.join(format!("speed-limits-{slot}-{rep}"));
            let _ = std::fs::remove_dir_all(&out_dir);
            let opts = LimitOptions { out_dir: out_dir.clone(), resume: false, shard: None };
            let t0 = Instant::now();
            let report = pool.install(|| run_limit_study(&study, &opts)).map_err(|e| format!("speed-limits: {e}"))?;
            let wall = t0.elapsed().as_secs_f64();
            let _ = std::fs::remove_dir_all(&out_dir);
            eprintln!("[bench] speed-limits: {threads}, run {}: {wall:.3} s ({} runs)", rep + 1, report.evaluations);
            runs = (report.combinations, report.evaluations, report.plain_grid_runs);
            times[slot].push(wall);
        }
    }
    let (combinations, evaluations, plain) = runs;
    let label = format!("speed-limits ({combinations} combinations)");
    let w1 = r.timed("speed_limits_wall_1t", &format!("{label}, 1 thread: wall"), &times[0], 1.0, "s");
    let w2 = r.timed("speed_limits_wall_2t", &format!("{label}, 2 threads: wall"), &times[1], 1.0, "s");
    r.derived("speed_limits_speedup", "speed-limits: 2 threads over 1 thread", w1 / w2, "x", "ratio of medians");
    r.derived("speed_limits_runs", "speed-limits: runs (scan + bisection)", evaluations as f64, "runs", "counted");
    r.derived(
        "speed_limits_plain_grid_runs",
        "speed-limits: runs of a plain grid at the scan's 0.5 m/s",
        plain as f64,
        "runs",
        "combinations × scan values",
    );
    r.derived(
        "speed_limits_runs_ratio",
        "speed-limits: runs / plain grid's runs",
        evaluations as f64 / plain as f64,
        "x",
        "ratio",
    );
    r.extra.insert(
        "speed_limits".into(),
        json!({"combinations": combinations, "runs": evaluations, "plain_grid_runs": plain, "reps": reps}),
    );
    Ok(())
}
