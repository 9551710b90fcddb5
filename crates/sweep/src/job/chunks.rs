//! Cutting a grid into chunks of consecutive points, and dealing the chunks to shards: the units
//! a job's threads take, its checkpoints hold and its shards share.

use crate::study::Study;

/// Shard `index` of `count` (`K/N` on the command line): a deterministic share of a study's chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    /// K, from 0 to `count` − 1.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `K/N`; the error is the message for `--shard`.
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s}: expected K/N with N ≥ 1 and 0 ≤ K < N, for example 0/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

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
        r.clone().map(|i| study.case(i).map(|c| c.end_time_s() / c.time_step_s()).unwrap_or(1.0)).sum()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_from_k_of_n_and_refuse_the_rest() {
        assert_eq!("2/5".parse::<Shard>(), Ok(Shard { index: 2, count: 5 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard { index: 0, count: 1 }));
        for bad in ["5/5", "0/0", "1", "-1/2", "a/b", "1/2/3", ""] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.starts_with(&format!("--shard {bad}:")) && e.contains("K/N"), "{bad}: {e}");
        }
    }
}
