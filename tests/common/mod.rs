//! Helpers shared by the integration tests: run the binary as a user does.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use wheelflat_sweep::table::{Kind, Table};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The independent solvers' reference tables, bundled with the repository (tests/data/README.md).
pub fn reference() -> PathBuf {
    root().join("tests").join("data").join("reference")
}

pub fn wheelflat(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wheelflat")).args(args).current_dir(root()).output().expect("run wheelflat")
}

/// `wheelflat args` with `WHEELFLAT_FAULT=fault` (the job runner's test-only fault injection).
pub fn faulted(fault: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wheelflat"))
        .env("WHEELFLAT_FAULT", fault)
        .args(args)
        .output()
        .expect("run wheelflat")
}

/// Runs the binary and insists on success; returns stdout.
pub fn ok(args: &[&str]) -> String {
    let out = wheelflat(args);
    assert!(
        out.status.success(),
        "wheelflat {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

pub fn study(name: &str) -> String {
    root().join("studies").join(name).display().to_string()
}

pub fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `wheelflat simulate CASE --json` on a bundled case file: the summary object.
pub fn simulate_json(case_file: &str, out: &Path) -> serde_json::Value {
    let text = ok(&["simulate", &study(case_file), "--out", &s(out), "--json"]);
    serde_json::from_str(text.trim()).expect("--json prints one JSON object")
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// The largest [`rel`] over two columns, NaN-safe: a NaN difference counts as infinite (and fails).
pub fn largest_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| rel(*x, *y)).map(|d| if d.is_nan() { f64::INFINITY } else { d }).fold(0.0, f64::max)
}

/// Reads a reference CSV into rows of name → text.
pub fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (the reference tables live in tests/data/reference)", path.display()));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| head.iter().cloned().zip(l.split(',').map(String::from)).collect())
        .collect()
}

/// The two tables hold the same columns with the same values, bit for bit (NaN-safe: the
/// discrete track's summary fields are NaN on the continuous one).
pub fn assert_same(a: &Table, b: &Table, what: &str) {
    assert_eq!(a.schema(), b.schema(), "{what}");
    for (name, kind) in a.schema() {
        match kind {
            Kind::F64 => {
                let bits = |t: &Table| t.f64s(&name).unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a), bits(b), "{what}: column {name}");
            }
            Kind::Str => assert_eq!(a.strs(&name), b.strs(&name), "{what}: column {name}"),
        }
    }
}
