//! Discrete sleepers through the binary: `simulate` (summary fields, per-sleeper values, NaN and
//! null for what does not apply) and `green` (the bay-position flag, the point receptance above a
//! sleeper and at midspan with its pinned-pinned peak), and `sleeper-position` by both methods.

mod common;
use common::*;
use wheelflat_sweep::table::read_parquet;

#[test]
fn simulate_on_sleepers_writes_the_sleeper_fields() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sleepers.json");
    std::fs::write(&file, r#"{"speed_m_s": 30, "flat_passages": 2, "support": "discrete", "sleeper_offset_m": 0.2}"#)
        .unwrap();
    let out = dir.path().join("out");
    let summary = simulate_json(&s(&file), &out);
    assert!(summary["peak_pad_force_n_m"].is_null() && summary["peak_ballast_force_n_m"].is_null());
    let seat = summary["peak_rail_seat_force_n"].as_f64().unwrap();
    let ballast = summary["peak_ballast_force_n"].as_f64().unwrap();
    assert!(seat > 50_000.0 && ballast > 50_000.0, "{seat} {ballast}");
    let per = &summary["per_sleeper"];
    assert!(rel(per["sleeper_mass_kg"].as_f64().unwrap(), 184.0 * 0.6) < 1e-12);
    assert!(rel(per["pad_stiffness_n_m"].as_f64().unwrap(), 4.0e8 * 0.6) < 1e-12);
    assert!(rel(per["ballast_damping_n_s_m"].as_f64().unwrap(), 1.17e5 * 0.6) < 1e-12);
    let (h, _) = read_parquet(&out.join("history.parquet")).unwrap();
    let seat_history = h.f64s("rail_seat_force_n").unwrap();
    assert!(seat_history.iter().all(|x| x.is_finite()));
    assert!(h.f64s("pad_force_n_m").unwrap().iter().all(|x| x.is_nan()));
    // On the continuous track the sleeper fields are null, and there are no per-sleeper values.
    let file = dir.path().join("continuous.json");
    std::fs::write(&file, r#"{"speed_m_s": 30, "flat_passages": 2}"#).unwrap();
    let summary = simulate_json(&s(&file), &dir.path().join("c"));
    assert!(summary["peak_rail_seat_force_n"].is_null() && summary.get("per_sleeper").is_none());
}

/// Above the track's own resonance (about 150 Hz), the point receptance at midspan peaks at the
/// pinned-pinned frequency, 1 285.3 Hz for the Euler rail on d = 0.6 m (1 280 or 1 290 Hz on the
/// 10 Hz grid); above a sleeper it is many times smaller there.
#[test]
fn green_on_sleepers_writes_the_receptance_above_a_sleeper_and_at_midspan() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sleepers.json");
    std::fs::write(&file, r#"{"speed_m_s": 20, "support": "discrete", "green_max_frequency_hz": 3000}"#).unwrap();
    let out = dir.path().join("out");
    ok(&["green", &s(&file), "--out", &s(&out), "--bay-position-m", "0.3"]);
    let (r, _) = read_parquet(&out.join("receptance.parquet")).unwrap();
    let f = r.f64s("frequency_hz").unwrap();
    let peak_of = |name: &str| {
        let g = r.f64s(name).unwrap();
        let k = (0..g.len()).filter(|&k| f[k] > 500.0).max_by(|&a, &b| g[a].total_cmp(&g[b])).unwrap();
        (f[k], g[k])
    };
    let (f_mid, g_mid) = peak_of("receptance_midspan_abs_m_n");
    println!("midspan receptance peaks (above 500 Hz) at {f_mid} Hz");
    assert!((f_mid - 1285.3).abs() < 10.0, "{f_mid}");
    let above = r.f64s("receptance_above_sleeper_abs_m_n").unwrap();
    let k = f.iter().position(|&x| x == f_mid).unwrap();
    assert!(g_mid > 5.0 * above[k], "{g_mid} vs {}", above[k]);
    let (g, _) = read_parquet(&out.join("green.parquet")).unwrap();
    assert!(g.f64s("moving_green_m_n_s").unwrap().iter().all(|x| x.is_finite()));
    // Outside the bay: bad input.
    let bad = wheelflat(&["green", &s(&file), "--out", &s(&out), "--bay-position-m", "0.6"]);
    assert_eq!(bad.status.code(), Some(2), "{}", String::from_utf8_lossy(&bad.stderr));
}

/// `studies/sleeper-position.json` (5-40 m/s × 12 offsets across the bay) by both methods: on
/// sleepers the fast method takes the displacement's and the moment's sums by FFT, the literal
/// method's sums to rounding, and the sleepers' forces by their kernels' exponential fits, within
/// the fits' bound (10⁻⁵ of the static force under the largest contact force); the issue asks for
/// 10⁻⁴ on every point's peak force. Measured: 1.9·10⁻⁹ (peak force), 6.1·10⁻¹⁰ (moment): a
/// rounding's change moves a Newton iteration count of the contact, and the run carries it;
/// 6.8·10⁻⁸ (rail seat) and 2.4·10⁻⁷ (ballast), the fits.
#[test]
fn sleeper_position_study_by_both_methods() {
    let dir = tempfile::tempdir().unwrap();
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study("sleeper-position.json")).unwrap()).unwrap();
    let mut peaks = Vec::new();
    for method in ["fast", "literal"] {
        json["base"]["solver_method"] = method.into();
        let file = dir.path().join(format!("sleeper-position-{method}.json"));
        std::fs::write(&file, json.to_string()).unwrap();
        let out = dir.path().join(method);
        ok(&["sweep", &s(&file), "--out", &s(&out), "--quiet", "--threads", "2"]);
        let (t, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
        assert!(t.strs("status").unwrap().iter().all(|s| s == "ok"));
        peaks.push(t);
    }
    // The contact force and the moment to rounding (the FFT sums); the sleepers' forces within their
    // fits' bound (1e-5 of the static rail-seat force under the largest contact force).
    for (field, tolerance) in [
        ("peak_force_n", 2e-8),
        ("peak_bending_moment_nm", 2e-8),
        ("peak_rail_seat_force_n", 1e-5),
        ("peak_ballast_force_n", 1e-5),
    ] {
        let (a, b) = (peaks[0].f64s(field).unwrap(), peaks[1].f64s(field).unwrap());
        assert_eq!(a.len(), 96);
        let d = largest_rel(a, b);
        println!("sleeper-position: largest fast/literal difference in {field} {d:.2e} over {} points", a.len());
        assert!(d < tolerance, "{field}: {d:e}");
    }
}
