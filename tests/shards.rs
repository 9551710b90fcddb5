//! Shards of a study, merged, equal the single-machine run bit for bit; merge names missing shards.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::read_parquet;

pub const SMALL: &str = r#"{
  "name": "shardme",
  "description": "a small study to shard",
  "base": {"flat_passages": 2},
  "grid": {
    "vehicle_model": ["vehicle", "wheel_only"],
    "pad_stiffness_n_m2": [2e8, 4e8],
    "speed_m_s": {"start": 5, "stop": 40, "step": 1}
  }
}"#;

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

#[test]
fn shards_merged_equal_the_single_machine_run() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("shardme.json");
    std::fs::write(&study, SMALL).unwrap();
    let single = dir.path().join("single");
    ok(&["sweep", &s(&study), "--out", &s(&single), "--quiet"]);
    let (expected, expected_meta) = read_parquet(&single.join("peaks.parquet")).unwrap();
    // 144 points in 2-point chunks: several row groups of whole chunks, which merge must gather
    // as the single run did.
    use parquet::file::reader::FileReader;
    let file = std::fs::File::open(single.join("peaks.parquet")).unwrap();
    let groups: Vec<i64> = parquet::file::reader::SerializedFileReader::new(file)
        .unwrap()
        .metadata()
        .row_groups()
        .iter()
        .map(|g| g.num_rows())
        .collect();
    assert_eq!(groups, [64, 64, 16]);
    for n in [1usize, 3, 7] {
        let out = dir.path().join(format!("n{n}"));
        let mut seen = 0;
        for k in 0..n {
            ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--shard", &format!("{k}/{n}")]);
            let (part, _) = read_parquet(&out.join(format!("shard-{k}-of-{n}.parquet"))).unwrap();
            seen += part.rows();
        }
        assert_eq!(seen, expected.rows(), "every point in exactly one shard (N = {n})");
        ok(&["merge", &s(&out)]);
        let (merged, meta) = read_parquet(&out.join("peaks.parquet")).unwrap();
        assert_same(&merged, &expected, &format!("N = {n}"));
        assert_eq!(meta, expected_meta);
        assert_eq!(
            bytes(&out.join("peaks.parquet")),
            bytes(&single.join("peaks.parquet")),
            "N = {n}: same file, byte for byte"
        );
        let (dataset_rows, _) = read_parquet(&out.join("dataset/vehicle_model=vehicle/part-0.parquet")).unwrap();
        assert_eq!(dataset_rows.rows(), expected.rows() / 2);
    }
}

#[test]
fn merge_names_the_missing_shards() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("shardme.json");
    std::fs::write(&study, SMALL).unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet", "--shard", "1/4"]);
    let r = wheelflat(&["merge", &s(&out)]);
    assert_eq!(r.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(msg.contains("missing shards 0/4, 2/4, 3/4"), "{msg}");
    assert!(!out.join("peaks.parquet").exists());
}

#[test]
fn shards_are_balanced_in_cost() {
    // Slow speeds cost far more steps than fast ones: the cost-dealt shards stay within 35%.
    let study = wheelflat_sweep::study::Study::from_json_str(
        r#"{"name": "b", "base": {"flat_passages": 4}, "grid": {"pad_stiffness_n_m2": [2e8, 4e8], "speed_m_s": {"start": 1, "stop": 40, "step": 0.5}}}"#,
    )
    .unwrap();
    let chunks = wheelflat_sweep::sweep::chunks(study.count());
    let cost = |k: usize, n: usize| -> f64 {
        wheelflat_sweep::sweep::shard_chunks(&study, k, n)
            .iter()
            .flat_map(|&c| chunks[c].clone())
            .map(|i| {
                let c = study.case(i).unwrap();
                c.end_time_s() / c.time_step_s()
            })
            .sum()
    };
    for n in [3, 7] {
        let costs: Vec<f64> = (0..n).map(|k| cost(k, n)).collect();
        let (lo, hi) = costs.iter().fold((f64::MAX, 0.0_f64), |(a, b), &c| (a.min(c), b.max(c)));
        assert!(hi / lo < 1.35, "N = {n}: shard costs {costs:?}");
    }
}

#[test]
fn merge_refuses_shards_of_different_studies() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    std::fs::write(&a, SMALL).unwrap();
    std::fs::write(&b, SMALL.replace("\"step\": 1", "\"step\": 7")).unwrap();
    let out = dir.path().join("out");
    ok(&["sweep", &s(&a), "--out", &s(&out), "--quiet", "--shard", "0/2"]);
    ok(&["sweep", &s(&b), "--out", &s(&out), "--quiet", "--shard", "1/2"]);
    let r = wheelflat(&["merge", &s(&out)]);
    assert_eq!(r.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(msg.contains("shard 1") && msg.contains("wheelflat.study"), "{msg}");
    assert!(!out.join("peaks.parquet").exists());
}
