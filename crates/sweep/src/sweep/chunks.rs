//! Cutting a grid into chunks of consecutive points, and dealing the chunks to shards.

use crate::study::Study;

/// The number of points per chunk: a function of the grid size only.
pub fn chunk_points(total: usize) -> usize {
    total.div_ceil(128).clamp(1, 512)
}

/// The chunks (ranges of point indices) of a grid.
pub fn chunks(total: usize) -> Vec<std::ops::Range<usize>> {
    let size = chunk_points(total);
    (0..total.div_ceil(size)).map(|c| c * size..((c + 1) * size).min(total)).collect()
}

/// The chunks of shard `k` of `n`: chunks are dealt to shards by estimated cost (simulated steps),
/// largest first to the least loaded shard, so shards take about the same time.
pub fn shard_chunks(study: &Study, k: usize, n: usize) -> Vec<usize> {
    let all = chunks(study.count());
    let cost = |r: &std::ops::Range<usize>| -> f64 {
        r.clone().map(|i| study.case(i).map(|c| c.end_time_s() / c.time_step_s).unwrap_or(1.0)).sum()
    };
    let mut order: Vec<(f64, usize)> = all.iter().enumerate().map(|(i, r)| (cost(r), i)).collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut load = vec![0.0_f64; n];
    let mut mine = Vec::new();
    for (c, i) in order {
        let s = (0..n).min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b))).expect("n >= 1");
        load[s] += c;
        if s == k {
            mine.push(i);
        }
    }
    mine.sort_unstable();
    mine
}
