//! Figs. 7 and 8 reproduced by running the bundled studies, as they are, through the binary; the
//! features asserted are the paper's, as the independent solver of `tests/data/reference/` shows
//! them. Also: the reference curves point by point, the Parquet file read back (in Rust and in
//! Python), and bit-identical results whatever the thread count.

mod common;
use common::*;
use std::path::Path;
use wheelflat_sweep::table::{read_parquet, Kind, Table};

fn sweep(study_file: &str, out: &Path, threads: &str) -> String {
    ok(&["sweep", study_file, "--out", &s(out), "--threads", threads, "--quiet"])
}

/// (speed, peak) of the rows matching `filter`, sorted by speed.
fn curve(t: &Table, filter: impl Fn(usize) -> bool) -> Vec<(f64, f64)> {
    let (v, p) = (t.f64s("speed_m_s").unwrap(), t.f64s("peak_force_n").unwrap());
    let mut c: Vec<(f64, f64)> = (0..t.rows()).filter(|&r| filter(r)).map(|r| (v[r], p[r])).collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    c
}

fn at(c: &[(f64, f64)], v: f64) -> f64 {
    c.iter().find(|p| (p.0 - v).abs() < 1e-9).unwrap_or_else(|| panic!("no point at {v} m/s")).1
}

#[test]
fn fig7_features_and_the_simulate_point() {
    let dir = tempfile::tempdir().unwrap();
    let line = sweep(&study("fig7.json"), dir.path(), "2");
    assert!(line.contains("0 failed"), "{line}");
    let (t, meta) = read_parquet(&dir.path().join("peaks.parquet")).unwrap();
    assert!(dir.path().join("peaks.svg").exists());
    let model = t.strs("vehicle_model").unwrap().to_vec();
    let vehicle = curve(&t, |r| model[r] == "vehicle");
    let wheel = curve(&t, |r| model[r] == "wheel_only");
    // The low-speed maximum of the vehicle curve lies between 5 and 8 m/s ...
    let low: Vec<_> = vehicle.iter().filter(|p| p.0 <= 10.0).collect();
    let max = low.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!((5.0..=8.0).contains(&max.0), "low-speed maximum at {} m/s", max.0);
    // ... and the curve falls after it to a minimum between 10 and 15 m/s.
    let after: Vec<_> = vehicle.iter().filter(|p| p.0 > max.0 && p.0 <= 20.0).collect();
    let min = after.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!((10.0..=15.0).contains(&min.0), "minimum after the maximum at {} m/s", min.0);
    for w in vehicle.iter().filter(|p| p.0 >= max.0 && p.0 <= min.0).collect::<Vec<_>>().windows(2) {
        assert!(w[1].1 < w[0].1, "the vehicle curve must fall from {} to {} m/s", w[0].0, w[1].0);
    }
    // The wheel alone gives higher peaks than the vehicle from 2 to 19 m/s.
    for &(v, p) in vehicle.iter().filter(|p| (2.0..=19.0).contains(&p.0)) {
        assert!(at(&wheel, v) > p, "wheel-only below vehicle at {v} m/s");
    }
    // Above 15 m/s the peak rises with speed.
    for w in vehicle.iter().filter(|p| p.0 >= 15.0).collect::<Vec<_>>().windows(2) {
        assert!(w[1].1 > w[0].1, "vehicle curve does not rise from {} to {} m/s", w[0].0, w[1].0);
    }
    for pair in [15.0, 20.0, 30.0, 40.0].windows(2) {
        assert!(
            at(&wheel, pair[1]) > at(&wheel, pair[0]),
            "wheel-only curve does not rise from {} to {}",
            pair[0],
            pair[1]
        );
    }
    // The 15 m/s vehicle point equals `wheelflat simulate` on the same case, to the bit.
    let study_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study("fig7.json")).unwrap()).unwrap();
    let mut case = study_json["base"].as_object().unwrap().clone();
    case.insert("vehicle_model".into(), "vehicle".into());
    case.insert("speed_m_s".into(), 15.0.into());
    let case_path = dir.path().join("point.json");
    std::fs::write(&case_path, serde_json::to_string(&case).unwrap()).unwrap();
    let text = ok(&["simulate", &s(&case_path), "--out", &s(&dir.path().join("point")), "--json"]);
    let single: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows: Vec<usize> =
        (0..t.rows()).filter(|&r| model[r] == "vehicle" && t.f64s("speed_m_s").unwrap()[r] == 15.0).collect();
    assert_eq!(rows.len(), 1);
    for name in wheelflat_core::Summary::NAMES {
        let sweep_value = t.f64s(name).unwrap()[rows[0]];
        // null in summary.json is NaN in Parquet (the discrete track's fields on this continuous one).
        let Some(single_value) = single[name].as_f64() else {
            assert!(single[name].is_null() && sweep_value.is_nan(), "{name}: sweep {sweep_value} vs {}", single[name]);
            continue;
        };
        assert_eq!(
            sweep_value.to_bits(),
            single_value.to_bits(),
            "{name}: sweep {sweep_value} vs simulate {single_value}"
        );
    }
    // Metadata: the study, the engine version and the method settings.
    let keys: Vec<&str> = meta.iter().map(|(k, _)| k.as_str()).collect();
    for k in ["wheelflat.study", "wheelflat.engine_version", "wheelflat.method"] {
        assert!(keys.contains(&k), "metadata {k} missing: {keys:?}");
    }
}

#[test]
fn fig8_pads_and_loads() {
    let dir = tempfile::tempdir().unwrap();
    let line = sweep(&study("fig8.json"), dir.path(), "2");
    // Two pad stiffnesses, each on two frequency grids (the automatic f_max is 20 kHz from
    // 30 m/s): the track part is computed exactly four times.
    assert!(line.contains("4 track Green's functions"), "{line}");
    let (t, _) = read_parquet(&dir.path().join("peaks.parquet")).unwrap();
    let (load, pad) = (t.f64s("static_load_n").unwrap().to_vec(), t.f64s("pad_stiffness_n_m2").unwrap().to_vec());
    let c = |l: f64, k: f64| curve(&t, |r| load[r] == l && pad[r] == k);
    for l in [44e3, 100e3] {
        let (soft, stiff) = (c(l, 2e8), c(l, 4e8));
        // At the low-speed maximum (6-7 m/s) the softer pad gives the lower peak ...
        for v in [6.0, 6.5, 7.0] {
            assert!(at(&soft, v) < at(&stiff, v), "P0 = {l}: softer pad not lower at {v} m/s");
        }
        // ... and at 40 m/s the higher one.
        assert!(at(&soft, 40.0) > at(&stiff, 40.0), "P0 = {l}: softer pad not higher at 40 m/s");
    }
    // The heavier load gives the higher peak everywhere.
    for k in [2e8, 4e8] {
        for (&(v, light), &(_, heavy)) in c(44e3, k).iter().zip(c(100e3, k).iter()) {
            assert!(heavy > light, "kr = {k}: heavier load not higher at {v} m/s");
        }
    }
}

#[test]
fn reference_curves_point_by_point() {
    let reference = reference();
    let mut rows = read_csv(&reference.join("fig7.csv"));
    rows.extend(read_csv(&reference.join("fig8.csv")));
    // One zipped axis: every reference run, with its own speed, load, pad, model and passages.
    let col =
        |name: &str, number: bool| -> serde_json::Value {
            rows.iter()
                .map(|r| {
                    if number {
                        serde_json::json!(r[name].parse::<f64>().unwrap())
                    } else {
                        serde_json::json!(r[name])
                    }
                })
                .collect()
        };
    let study = serde_json::json!({
        "name": "reference",
        "description": "the runs of tests/data/reference",
        "base": {"flat_shape": "rounded", "flat_length_m": 0.072, "flat_depth_m": 0.0006},
        "zip": [{
            "speed_m_s": col("speed_m_s", true),
            "static_load_n": col("static_load_n", true),
            "pad_stiffness_n_m2": col("pad_stiffness_n_m2", true),
            "vehicle_model": col("vehicle_model", false),
            "flat_passages": col("flat_passages", true),
        }]
    });
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("reference.json");
    std::fs::write(&file, study.to_string()).unwrap();
    sweep(&s(&file), &dir.path().join("out"), "2");
    let (t, _) = read_parquet(&dir.path().join("out/peaks.parquet")).unwrap();
    let peaks = t.f64s("peak_force_n").unwrap();
    assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"), "every reference run must succeed");
    let mut worst = (0.0_f64, String::new());
    for (r, row) in rows.iter().enumerate() {
        let d = rel(peaks[r], row["peak_force_n"].parse().unwrap());
        // NaN counts as the worst difference of all.
        if !(d <= worst.0) {
            worst = (
                d,
                format!(
                    "{} at {} m/s, P0 {}, kr {}",
                    row["vehicle_model"], row["speed_m_s"], row["static_load_n"], row["pad_stiffness_n_m2"]
                ),
            );
        }
    }
    println!(
        "largest difference from the reference: {:.3}% ({}), over {} points",
        100.0 * worst.0,
        worst.1,
        rows.len()
    );
    assert!(worst.0 < 0.03, "largest difference {:.3}% at {}", 100.0 * worst.0, worst.1);
}

/// 12 points over two models, three speeds and two pads: the schema, thread and reader checks run it.
const SMALL_STUDY: &str = r#"{"name": "small", "description": "threads and readers",
    "base": {"flat_passages": 2},
    "grid": {"vehicle_model": ["vehicle", "wheel_only"], "speed_m_s": [10, 20, 30], "pad_stiffness_n_m2": [2e8, 4e8]}}"#;

#[test]
fn peaks_parquet_schema_and_threads() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("small.json");
    std::fs::write(&file, SMALL_STUDY).unwrap();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    sweep(&s(&file), &one, "1");
    sweep(&s(&file), &two, "2");
    let (a, meta) = read_parquet(&one.join("peaks.parquet")).unwrap();
    let (b, _) = read_parquet(&two.join("peaks.parquet")).unwrap();
    assert_eq!(a.rows(), 12);
    // Bit-identical whatever the thread count (NaN-safe: compare bits).
    assert_eq!(a.schema(), b.schema());
    for (name, kind) in a.schema() {
        match kind {
            Kind::F64 => {
                let bits = |t: &Table| t.f64s(&name).unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "column {name}");
            }
            Kind::Str => assert_eq!(a.strs(&name), b.strs(&name), "column {name}"),
        }
    }
    // The schema: every case parameter, the summary fields, status; numbers f64, names strings.
    for name in wheelflat_core::Case::NAMES.iter().chain(wheelflat_core::Summary::NAMES.iter()) {
        let kind = a.schema().into_iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no column {name}")).1;
        let names = [
            "vehicle_model",
            "flat_shape",
            "solver_method",
            "rail_model",
            "support",
            "wheel_profile_file",
            "rail_profile_file",
            "rail_roughness",
            "contact_filter",
            "flat_wheel",
            "time_quadrature",
        ];
        let expect = if names.contains(name) { Kind::Str } else { Kind::F64 };
        assert_eq!(kind, expect, "{name}");
    }
    assert!(a.strs("status").unwrap().iter().all(|s| s == "ok"));
    // Rows in grid order: the first axis slowest.
    let v = a.f64s("speed_m_s").unwrap();
    assert_eq!(&v[..4], &[10.0, 10.0, 20.0, 20.0]);
    assert_eq!(a.strs("vehicle_model").unwrap()[6], "wheel_only");
    assert_eq!(a.f64s("body_mass_kg").unwrap()[0], 9250.0);
    assert!(meta.iter().any(|(k, v)| k == "wheelflat.study" && v.contains("threads and readers")));
    // `wheelflat plot` redraws the chart from the Parquet file: one line per model × pad.
    let svg = dir.path().join("redrawn.svg");
    ok(&["plot", &s(&one.join("peaks.parquet")), "--out", &s(&svg)]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("vehicle_model=wheel_only, pad_stiffness_n_m2=4e8") && text.contains("speed (m/s)"));
    // Design questions by any summary field: a list of them, each answered per speed band with
    // what the chosen value costs by the other criteria.
    let choose = dir.path().join("choose.json");
    std::fs::write(
        &choose,
        r#"{"name": "choose", "base": {"flat_passages": 2},
            "grid": {"pad_stiffness_n_m2": [2e8, 4e8], "speed_m_s": [10, 20, 30, 40]},
            "choose": [{"parameter": "pad_stiffness_n_m2", "speed_bands_m_s": [10, 25, 40]},
                       {"parameter": "pad_stiffness_n_m2", "speed_bands_m_s": [10, 25, 40], "field": "peak_ballast_force_n_m"}]}"#,
    )
    .unwrap();
    let printed = ok(&["sweep", &s(&choose), "--out", &s(&dir.path().join("choose")), "--quiet"]);
    assert!(printed.contains("lowest peak_ballast_force_n_m with pad_stiffness_n_m2"), "{printed}");
    let answer: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("choose/choice.json")).unwrap()).unwrap();
    let (table, _) = read_parquet(&dir.path().join("choose/peaks.parquet")).unwrap();
    let choices = answer["choices"].as_array().unwrap();
    assert_eq!(choices.len(), 2);
    for (choice, field) in choices.iter().zip(["peak_force_n", "peak_ballast_force_n_m"]) {
        assert_eq!(choice["field"], field);
        for band in choice["bands"].as_array().unwrap() {
            let (lo, hi) = (band["speed_from_m_s"].as_f64().unwrap(), band["speed_to_m_s"].as_f64().unwrap());
            // The chosen pad's worst field over the band is the lowest of the pads' worst.
            let worst = |pad: f64| {
                (0..table.rows())
                    .filter(|&r| {
                        let v = table.f64s("speed_m_s").unwrap()[r];
                        table.f64s("pad_stiffness_n_m2").unwrap()[r] == pad
                            && v >= lo
                            && v <= hi
                            && (v < hi || hi == 40.0)
                    })
                    .map(|r| table.f64s(field).unwrap()[r])
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let chosen = band["pad_stiffness_n_m2"].as_f64().unwrap();
            assert_eq!(band[format!("worst_{field}")].as_f64().unwrap(), worst(chosen));
            assert!(worst(chosen) <= worst(2e8).min(worst(4e8)));
            for criterion in ["peak_force_n", "peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m"]
            {
                assert!(band[format!("worst_{criterion}")].as_f64().unwrap() > 0.0, "{criterion}");
            }
        }
    }
    // Any summary field, by --field; a name that is not one is bad input (exit 2), naming the fields.
    ok(&["plot", &s(&one.join("peaks.parquet")), "--out", &s(&svg), "--field", "peak_ballast_force_n_m"]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("small: peak_ballast_force_n_m"));
    let bad = wheelflat(&["plot", &s(&one.join("peaks.parquet")), "--out", &s(&svg), "--field", "ballast"]);
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--field ballast") && stderr.contains("peak_pad_force_n_m"), "{stderr}");
}

#[test]
fn fast_method_within_5e_5_of_literal_on_every_point_of_fig7_and_fig8_and_the_loads_within_1e_4() {
    for name in ["fig7.json", "fig8.json"] {
        let dir = tempfile::tempdir().unwrap();
        let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(study(name)).unwrap()).unwrap();
        sweep(&study(name), &dir.path().join("fast"), "2");
        json["base"]["solver_method"] = "literal".into();
        let literal_file = dir.path().join(name);
        std::fs::write(&literal_file, json.to_string()).unwrap();
        sweep(&s(&literal_file), &dir.path().join("literal"), "2");
        let (fast, _) = read_parquet(&dir.path().join("fast/peaks.parquet")).unwrap();
        let (literal, _) = read_parquet(&dir.path().join("literal/peaks.parquet")).unwrap();
        assert!(literal.strs("solver_method").unwrap().iter().all(|m| m == "literal"));
        let (a, b) = (fast.f64s("peak_force_n").unwrap(), literal.f64s("peak_force_n").unwrap());
        assert_eq!(a.len(), b.len());
        for t in [&fast, &literal] {
            assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
        }
        let worst = largest_rel(a, b);
        println!("{name}: largest fast/literal difference in peak_force_n {worst:.2e} over {} points", a.len());
        // Measured 3.9e-6 (fig7) and 4.7e-6 (fig8): about 10 times that.
        assert!(worst < 5e-5, "{name}: {worst}");
        // The track loads and the dynamic factor: within 10⁻⁴ (relative) on every point.
        for field in ["peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m", "dynamic_factor"] {
            let (a, b) = (fast.f64s(field).unwrap(), literal.f64s(field).unwrap());
            let worst = largest_rel(a, b);
            println!("{name}: largest fast/literal difference in {field} {worst:.2e}");
            assert!(worst < 1e-4, "{name}, {field}: {worst}");
        }
    }
}

/// A user's notebook: pyarrow, polars and DuckDB (installed by `make test`) open a sweep's
/// `peaks.parquet`, its dataset and a run's `history.parquet`, and read the same values, bit for
/// bit, as wheelflat wrote.
#[test]
#[ignore = "needs pyarrow, polars and duckdb: make test installs and runs it"]
fn python_readers_open_peaks_dataset_and_history() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("small.json");
    std::fs::write(&file, SMALL_STUDY).unwrap();
    let one = dir.path().join("one");
    sweep(&s(&file), &one, "2");
    let run = dir.path().join("run");
    ok(&["simulate", &study("paper-15ms-72mm.json"), "--out", &s(&run)]);
    let (history, _) = read_parquet(&run.join("history.parquet")).unwrap();
    let script = format!(
        r#"
import json, struct, sys, pyarrow.parquet as pq, polars as pl, duckdb
path = {peaks:?}
t = pq.read_table(path)
assert t.num_rows == 12, t.num_rows
assert str(t.schema.field("peak_force_n").type) == "double"
assert str(t.schema.field("vehicle_model").type) == "string"
meta = t.schema.metadata
assert b"wheelflat.study" in meta
df = pl.read_parquet(path)
assert df.height == 12 and df["status"].to_list() == ["ok"] * 12
assert df["peak_force_n"].to_list() == t.column("peak_force_n").to_pylist()
hive = pl.read_parquet({dataset:?} + "/**/*.parquet", hive_partitioning=True)
assert hive.height == 12 and sorted(hive["point"].to_list()) == list(range(12))
con = duckdb.connect()
n = con.execute("select count(*) from read_parquet(?, hive_partitioning=true)", [{dataset:?} + "/**/*.parquet"]).fetchone()[0]
assert n == 12, n
same = con.execute(
    "select count(*) from read_parquet(?) a join read_parquet(?, hive_partitioning=true) b "
    "on a.point = b.point and a.vehicle_model = b.vehicle_model and a.peak_force_n = b.peak_force_n",
    [path, {dataset:?} + "/**/*.parquet"]).fetchone()[0]
assert same == 12, same
h = pq.read_table({history:?})
# Every value as its IEEE bits, so that NaN (a field the track model does not have) compares too.
bits = lambda x: struct.unpack("<Q", struct.pack("<d", x))[0]
columns = {{name: [bits(x) for x in h.column(name).to_pylist()] for name in h.column_names}}
hp = pl.read_parquet({history:?})
hd = con.execute("select * from read_parquet(?)", [{history:?}]).fetchall()
for k, name in enumerate(h.column_names):
    assert [bits(x) for x in hp[name].to_list()] == columns[name], "polars: " + name
    assert [bits(row[k]) for row in hd] == columns[name], "duckdb: " + name
json.dump(columns, sys.stdout)
"#,
        peaks = s(&one.join("peaks.parquet")),
        dataset = s(&one.join("dataset")),
        history = s(&run.join("history.parquet")),
    );
    // `make test` installs the readers into a virtual environment (target/venv) and names its
    // interpreter in WHEELFLAT_PYTHON; without it, the python3 on the PATH.
    let python = std::env::var_os("WHEELFLAT_PYTHON").unwrap_or_else(|| "python3".into());
    let out =
        std::process::Command::new(&python).arg("-c").arg(&script).output().expect("run WHEELFLAT_PYTHON or python3");
    assert!(
        out.status.success(),
        "the Python readers failed in {} (make test installs pyarrow, polars and duckdb into target/venv \
         and sets WHEELFLAT_PYTHON):\n{}",
        python.to_string_lossy(),
        String::from_utf8_lossy(&out.stderr)
    );
    // The history as pyarrow read it, every value's bits as written.
    let read: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(read.len(), history.schema().len());
    for (name, values) in &read {
        let ours = history.f64s(name).unwrap_or_else(|| panic!("no column {name}"));
        let theirs: Vec<u64> = values.as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert_eq!(theirs, ours.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "{name}");
    }
}
