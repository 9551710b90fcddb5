//! The wheel and rail irregularities (docs/irregularities.md): the exact rolling geometry of a
//! tread against the reference's facts (tests/data/reference/irregularity/README.md), the rail's
//! dip and profile, and the contact deflection δ = z_w − w − z_r + η through the solver.

use std::f64::consts::PI;
use std::path::PathBuf;
use wheelflat_core::{Case, Flat, FlatShape, Problem};

const R: f64 = 0.42;

fn profile_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/irregularity/profiles").join(name)
}

/// A case with `json`'s parameters and the wheel profile's text loaded.
fn with_wheel(json: &str, text: &str) -> Problem {
    let mut case = Case::from_json_str(json).unwrap();
    case.load_file("wheel_profile_file", text).unwrap();
    case.resolve().unwrap().0
}

fn reference_wheel(name: &str, extra: &str) -> Problem {
    let text = std::fs::read_to_string(profile_path(name)).unwrap();
    with_wheel(&format!(r#"{{"flat_shape": "profile", "wheel_profile_file": "{name}"{extra}}}"#), &text)
}

/// Δr(θ) tabulated as CSV text at `n` angles over [0, 2π).
fn table_text(n: usize, dr: impl Fn(f64) -> f64) -> String {
    let mut s = String::from("angle_rad,radius_deviation_m\n");
    for i in 0..n {
        let th = 2.0 * PI * i as f64 / n as f64;
        s += &format!("{th:e},{:e}\n", dr(th));
    }
    s
}

/// A rounded flat read as Δr: −(e/2)(1 − cos(2πRθ/L)) for 0 ≤ Rθ ≤ L, finely tabulated there.
fn rounded_as_dr(length_m: f64, depth_m: f64) -> String {
    let mut s = String::from("angle_rad,radius_deviation_m\n");
    let n = 4000;
    let end = length_m / R;
    for i in 0..=n {
        let th = end * i as f64 / n as f64;
        let dr = -0.5 * depth_m * (1.0 - (2.0 * PI * R * th / length_m).cos());
        s += &format!("{th:e},{dr:e}\n");
    }
    s += "3.0,0\n";
    s
}

#[test]
fn a_chord_profile_rolls_as_the_fresh_flat() {
    let v = 10.0;
    let p = reference_wheel("wheel_chord_flat_72mm.csv", "");
    let fresh = Flat::new(FlatShape::Fresh, 0.072, Flat::fresh_depth(R, 0.072), R, 0.1).unwrap();
    let e = p.excitation();
    let mut worst = 0.0_f64;
    for i in 0..=20000 {
        let s = -0.01 + 0.09 * i as f64 / 20000.0;
        let t = 0.1 + s / v;
        worst = worst.max((e.drop_at(t, v) - fresh.drop_at(t, v)).abs());
    }
    assert!(worst < 1e-7, "the chord profile's drop is {worst:e} m from the fresh flat's");
    // The deepest point: R − sqrt(R² − l²) = 1.5457 mm at mid-flat.
    let o = e.outline().unwrap();
    assert!((o.max_drop_m() - 1.5457014e-3).abs() < 1e-7, "{}", o.max_drop_m());
    // The span the passages wait for, 2R·asin(l/R), and the rolled length of a turn, 0.09 mm short.
    assert!((p.flat().length_m() - 0.072088456025).abs() < 1e-9, "{}", p.flat().length_m());
    let short = 2.0 * PI * R - o.perimeter_m();
    assert!((short - (2.0 * R * (0.036 / R).asin() - 0.072)).abs() < 1e-9, "{short:e}");
    // Round elsewhere: the drop is exactly 0 half a turn on, and the idle check agrees.
    assert_eq!(e.drop_at(0.1 + 1.3 / v, v), 0.0);
    assert!(e.quiet_between(0.1 + 0.08 / v, 0.1 + 2.5 / v, v));
    assert!(!e.quiet_between(0.1 + 0.08 / v, 0.1 + 2.7 / v, v));
}

#[test]
fn a_rounded_flat_read_as_a_deviation_rides_higher_and_a_short_deep_one_is_bridged() {
    let json = r#"{"flat_shape": "profile", "wheel_profile_file": "dr.csv"}"#;
    // 72 mm × 0.6 mm: still 0.6 mm deep at mid-flat, but up to 0.135 mm above eq. 9 on the slopes.
    let p = with_wheel(json, &rounded_as_dr(0.072, 0.0006));
    let o = p.excitation().outline().unwrap();
    assert!((o.max_drop_m() - 0.0006).abs() < 2e-9, "{}", o.max_drop_m());
    let v = 10.0;
    let mut higher = 0.0_f64;
    for i in 0..=4000 {
        let s = 0.08 * i as f64 / 4000.0;
        let eq9 = if s <= 0.072 { 0.0003 * (1.0 - (2.0 * PI * s / 0.072).cos()) } else { 0.0 };
        higher = higher.max(eq9 - p.excitation().drop_at(0.1 + s / v, v));
    }
    assert!((higher - 0.135e-3).abs() < 0.005e-3, "rides {higher:e} m higher");
    // Concave outlines (2π²e/L² > 1/R): the wheel bridges the dip.
    for (l, e, bridged) in [(0.05, 0.001, 0.565e-3), (0.03, 0.0012, 0.245e-3)] {
        let p = with_wheel(json, &rounded_as_dr(l, e));
        let d = p.excitation().outline().unwrap().max_drop_m();
        assert!((d - bridged).abs() < 0.0015e-3, "{l} m × {e} m: the deepest drop is {d:e} m");
    }
}

#[test]
fn the_envelope_outline_has_the_rounded_flat_as_its_support_function() {
    // The envelope of h(c) = R − z_r(R·c) (the reference's table): its centre height with the
    // wheel turned by c is eq. 9 at R·c. Its centre travels ∫H dc, R·c less ∫z_r dc: 51 µm short at
    // the end of the flat, so that by position the drop is eq. 9 shifted by up to that.
    let p = reference_wheel("wheel_rounded_flat_72mm_0.6mm_envelope.csv", "");
    let o = p.excitation().outline().unwrap();
    let eq9 = |s: f64| if (0.0..=0.072).contains(&s) { 0.0003 * (1.0 - (2.0 * PI * s / 0.072).cos()) } else { 0.0 };
    let mut worst = 0.0_f64;
    for i in 0..=8000 {
        let s = -0.004 + 0.08 * i as f64 / 8000.0;
        worst = worst.max((R - o.height_at_angle(s / R) - eq9(s)).abs());
    }
    assert!(worst < 1e-9, "{worst:e}");
    // By position: the flat ends ∫z_r dc = (e/2)·(2l/R) = 51.4 µm early.
    let v = 15.0;
    let e = p.excitation();
    let early = 0.0003 * 0.072 / R;
    assert!(e.drop_at(0.1 + (0.072 - early - 2e-6) / v, v) > 0.0);
    assert_eq!(e.drop_at(0.1 + (0.072 - early + 2e-6) / v, v), 0.0);
}

#[test]
fn a_small_polygon_drops_by_minus_a_cos_and_lifts_by_its_second_order_term() {
    let (n, a) = (20u32, 1e-4);
    let p =
        Case::from_json_str(r#"{"flat_shape": "none", "wheel_polygon_order": 20, "wheel_polygon_amplitude_m": 1e-4}"#)
            .unwrap()
            .resolve()
            .unwrap()
            .0;
    let o = p.excitation().outline().unwrap();
    let nf = n as f64;
    // At the lowest point the drop is exactly −A.
    assert!((R - o.height_at_angle(0.0) + a).abs() < 1e-12);
    // Between, the second-order lift A²n²/(2R) = 4.76 µm where cos(nθ) = 0.
    let lift = a * a * nf * nf / (2.0 * R);
    assert!((lift - 4.762e-6).abs() < 1e-9);
    let at_zero = R - o.height_at_angle(PI / (2.0 * nf));
    assert!((at_zero + lift).abs() < 0.01 * lift, "{at_zero:e} vs {:e}", -lift);
    // Everywhere: the README's second-order formula, and a brute-force maximum over the outline.
    let mut worst_formula = 0.0_f64;
    let mut worst_brute = 0.0_f64;
    for i in 0..400 {
        let th = 2.0 * PI * i as f64 / (400.0 * nf);
        let (c, s) = ((nf * th).cos(), (nf * th).sin());
        let formula = -a * c - a * a * nf * nf * s * s / (2.0 * (R + a * nf * nf * c));
        let got = R - o.height_at_angle(th);
        worst_formula = worst_formula.max((got - formula).abs());
        let brute = (0..20001)
            .map(|k| {
                let psi = -0.02 + 0.04 * k as f64 / 20000.0;
                (R + a * (nf * (th + psi)).cos()) * psi.cos()
            })
            .fold(f64::MIN, f64::max);
        worst_brute = worst_brute.max((got - (R - brute)).abs());
    }
    assert!(worst_brute < 2e-9, "{worst_brute:e}");
    assert!(worst_formula < 0.05 * lift, "{worst_formula:e}");
    // The reference's table of the same polygon (36 000 points) rolls the same.
    let table = reference_wheel("wheel_polygon_n20_A0.1mm.csv", "");
    let t = table.excitation().outline().unwrap();
    let worst = (0..2000)
        .map(|i| (t.height_at_angle(i as f64 * 0.001) - o.height_at_angle(i as f64 * 0.001)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 2e-9, "{worst:e}");
    // With no quiet stretch the fast method's spans are never taken.
    assert!(!p.excitation().quiet_between(0.3, 0.3001, 20.0));
}

#[test]
fn the_tread_acts_from_t_0_and_repeats_every_rolled_turn() {
    let v = 30.0;
    let p = reference_wheel("wheel_chord_flat_72mm.csv", r#", "speed_m_s": 30"#);
    let e = p.excitation();
    let period = e.outline().unwrap().perimeter_m() / v;
    // Above 2πR/0.1 s = 26.4 m/s the flat meets the rail once before 0.1 s.
    for t in [0.1 + 0.001, 0.1 + 0.0012] {
        assert!(e.drop_at(t, v) > 1e-5);
        assert!((e.drop_at(t - period, v) - e.drop_at(t, v)).abs() < 1e-12);
    }
}

/// The reference's rows (tests/data/reference/irregularity/irregularity.csv) as (header, rows).
fn reference_rows() -> (Vec<String>, Vec<Vec<String>>) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/irregularity/irregularity.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let split = |l: &str| {
        // Cells may be quoted (with commas inside).
        let mut cells = Vec::new();
        let (mut cur, mut quoted) = (String::new(), false);
        for ch in l.chars() {
            match ch {
                '"' => quoted = !quoted,
                ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            }
        }
        cells.push(cur);
        cells
    };
    let header = split(lines.next().unwrap());
    (header, lines.filter(|l| !l.is_empty()).map(split).collect())
}

/// Every row of the reference through the solver (the tables loaded as `simulate` loads them):
/// the peaks within 2 %, the other fields within 3 % (rows with no flat: `max_force_n` over their
/// window, [0.1 s, end), which is the summary's window from `first_flat_time_s` on).
#[test]
fn every_reference_row_through_the_solver() {
    let (header, rows) = reference_rows();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name}"));
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/reference/irregularity");
    let mut worst: Vec<(String, String, f64)> = Vec::new();
    for row in &rows {
        let get = |name: &str| row[col(name)].clone();
        let mut json = serde_json::Map::new();
        for name in [
            "speed_m_s",
            "flat_length_m",
            "flat_depth_m",
            "wheel_profile_start_rad",
            "wheel_polygon_order",
            "wheel_polygon_amplitude_m",
            "rail_dip_length_m",
            "rail_dip_depth_m",
            "rail_dip_position_m",
            "rail_roughness_offset_db",
            "roughness_seed",
            "static_load_n",
            "first_flat_time_s",
            "flat_passages",
            "duration_s",
            "time_step_s",
        ] {
            if !get(name).is_empty() {
                json.insert(name.into(), serde_json::json!(get(name).parse::<f64>().unwrap()));
            }
        }
        for name in [
            "flat_shape",
            "wheel_profile_file",
            "rail_profile_file",
            "rail_roughness",
            "contact_filter",
            "vehicle_model",
            "rail_model",
            "support",
        ] {
            if !get(name).is_empty() {
                json.insert(name.into(), serde_json::json!(get(name)));
            }
        }
        let mut case = Case::from_json(&serde_json::Value::Object(json)).unwrap();
        for (parameter, path) in case.files() {
            let text = std::fs::read_to_string(base.join(&path)).unwrap();
            case.load_file(parameter, &text).unwrap();
        }
        let (problem, method) = case.resolve().unwrap();
        let s = wheelflat_core::solve(&problem, &method).unwrap().summary;
        let with_flat = !get("flat_passages").is_empty();
        let p0 = case.static_load_n;
        let mut check = |field: &str, got: f64, tolerance: f64| {
            let want: f64 = get(field).parse().unwrap();
            // Relative, and for a force near 0 (a minimum at loss of contact) relative to P0.
            let scale = if field.starts_with("min_force") { want.abs().max(p0) } else { want.abs() };
            let err = (got - want) / scale;
            println!("{:32} {:26} {got:14.6e} {want:14.6e} {:+.3}%", get("case"), field, 100.0 * err);
            assert!(err.abs() <= tolerance, "{}: {field} = {got} vs {want} ({:+.3} %)", get("case"), 100.0 * err);
            worst.push((get("group"), field.to_string(), err));
        };
        if with_flat {
            check("peak_force_n", s.peak_force_n, 0.02);
            check("first_impact_peak_n", s.first_impact_peak_n, 0.02);
            check("max_force_n", s.max_force_n, 0.02);
            check("min_force_n", s.min_force_n, 0.03);
            check("peak_bending_moment_nm", s.peak_bending_moment_nm, 0.02);
            check("peak_pad_force_n_m", s.peak_pad_force_n_m, 0.02);
            check("peak_ballast_force_n_m", s.peak_ballast_force_n_m, 0.02);
            let loss: f64 = get("loss_of_contact_s").parse().unwrap();
            if loss > 0.0 {
                check("loss_of_contact_s", s.loss_of_contact_s, 0.03);
            }
        } else {
            check("max_force_n", s.max_force_n, 0.02);
        }
    }
    let mut groups: Vec<String> = worst.iter().map(|w| w.0.clone()).collect();
    groups.dedup();
    for g in groups {
        let w = worst.iter().filter(|w| w.0 == g).max_by(|a, b| a.2.abs().total_cmp(&b.2.abs())).unwrap();
        println!("worst of {g}: {} {:+.3} %", w.1, 100.0 * w.2);
    }
}

/// The error of loading `text` as the file of `parameter` in a case of `json`, or of resolving it.
fn error_of(json: &str, parameter: &str, text: &str) -> String {
    let mut case = Case::from_json_str(json).unwrap();
    match case.load_file(parameter, text) {
        Err(e) => e.to_string(),
        Ok(()) => case.resolve().unwrap_err().to_string(),
    }
}

#[test]
fn bad_tables_and_parameters_are_refused_naming_the_file_the_line_and_the_fault() {
    let wheel = r#"{"flat_shape": "profile", "wheel_profile_file": "w.csv"}"#;
    let h = "angle_rad,radius_deviation_m\n";
    assert_eq!(
        error_of(wheel, "wheel_profile_file", &format!("{h}0,0\n0.2,-1e-4\n0.1,0\n")),
        "parameter `wheel_profile_file`: file `w.csv`, line 4: angles out of order: 0.1 does not follow 0.2 (they must grow strictly)"
    );
    assert_eq!(
        error_of(wheel, "wheel_profile_file", &format!("{h}0,0\n1,-1e-4\n6.283185307179586,-1e-5\n")),
        "parameter `wheel_profile_file`: file `w.csv`, line 4: not periodic: the row at 2π has Δr = -0.00001 m, but the table starts with Δr = 0 m at 0 rad"
    );
    assert_eq!(
        error_of(wheel, "wheel_profile_file", &format!("{h}0,0\n7,0\n")),
        "parameter `wheel_profile_file`: file `w.csv`, line 3: angle 7 rad is 2π or beyond: the table covers [0, 2π) and repeats itself"
    );
    assert_eq!(
        error_of(wheel, "wheel_profile_file", "angle,dr\n0,0\n"),
        "parameter `wheel_profile_file`: file `w.csv`, line 1: expected the header `angle_rad,radius_deviation_m`, found `angle,dr`"
    );
    assert_eq!(
        error_of(wheel, "wheel_profile_file", &format!("{h}0,0\n0.1,x\n")),
        "parameter `wheel_profile_file`: file `w.csv`, line 3: expected two finite numbers (angle_rad,radius_deviation_m), found `0.1,x`"
    );
    let deep = table_text(100, |th| if th < 0.1 { -0.03 } else { 0.0 });
    assert_eq!(
        error_of(wheel, "wheel_profile_file", &deep),
        "parameter `wheel_profile_file`: file `w.csv`, line 2: deviation too large: |Δr| = 0.03 m (with the polygon's 0 m) is more than 0.05 of the wheel radius 0.42 m"
    );
    let bands = r#"{"rail_roughness": "b.csv"}"#;
    assert_eq!(
        error_of(bands, "rail_roughness", "wavelength_m,level_db\n0.1,3\n0.07,2\n"),
        "parameter `rail_roughness`: file `b.csv`, line 3: unknown band: wavelength 0.07 m is not a one-third-octave band centre 10^(-b/10) m (nominal, within 3 %) from 10 m to 0.8 mm"
    );
    let rail = r#"{"rail_profile_file": "r.csv"}"#;
    assert_eq!(
        error_of(rail, "rail_profile_file", "x_m,rail_height_m\n0,0\n1,1e-4\n1,0\n"),
        "parameter `rail_profile_file`: file `r.csv`, line 4: positions out of order: 1 does not follow 1 (they must grow strictly)"
    );
    // Resolved before the file is loaded: the core reads no files.
    let e = Case::from_json_str(rail).unwrap().resolve().unwrap_err().to_string();
    assert!(e.starts_with("parameter `rail_profile_file`: file `r.csv`: the file was not loaded"), "{e}");
    let refused = |json: &str| Case::from_json_str(json).unwrap().resolve().unwrap_err().to_string();
    assert_eq!(
        refused(r#"{"rail_dip_length_m": 30, "rail_dip_depth_m": 0.001, "duration_s": 1.0}"#),
        "parameter `rail_dip_length_m` = 30.0: the dip is longer than the run: the wheel rolls 15.0000 m in it"
    );
    assert_eq!(
        refused(r#"{"flat_shape": "profile"}"#),
        "parameter `flat_shape` = profile: needs wheel_profile_file: the CSV of the tread's radius deviation"
    );
    assert_eq!(
        refused(r#"{"wheel_polygon_amplitude_m": 1e-4}"#),
        "parameter `wheel_polygon_order` = 0.0: must be 1 or more with a wheel_polygon_amplitude_m (0 is no polygon)"
    );
    assert_eq!(
        Case::from_json_str(r#"{"roughness_seed": 1.5}"#).unwrap_err().to_string(),
        "parameter `roughness_seed` = 1.5: expected a whole number from 0 to 9007199254740992"
    );
    assert_eq!(
        Case::from_json_str(r#"{"contact_filter": "iso"}"#).unwrap_err().to_string(),
        "parameter `contact_filter` = \"iso\": expected one of \"none\", \"cnossos\""
    );
}

/// A rough rail through the solver: η in the history, the band limit in the summary, two seeds
/// two rails, and the fast method (no idle spans on a rough rail) as the literal one.
#[test]
fn a_rough_rail_through_the_solver() {
    let run = |extra: &str| {
        let case = Case::from_json_str(&format!(r#"{{"flat_shape": "none", "duration_s": 0.3{extra}}}"#)).unwrap();
        let (p, m) = case.resolve().unwrap();
        (wheelflat_core::solve(&p, &m).unwrap(), p, m)
    };
    let (a, p, m) = run(r#", "rail_roughness": "iso3095", "speed_m_s": 40, "roughness_seed": 1"#);
    // 40 m/s, Δt = 40 µs (Nyquist 12.5 kHz), f_max = 20 kHz (automatic from 30 m/s): wavelengths
    // from 3.2 mm up are kept.
    let kept = a.summary.roughness_shortest_wavelength_m;
    assert!((0.0032..0.00321).contains(&kept), "{kept}");
    let h = &a.history;
    let i = h.t_s.len() / 2;
    assert_eq!(h.rail_height_m[i], p.excitation().rail_height_at(40.0 * h.t_s[i]));
    // δ = z_w − w − z_r + η at every node (to round-off).
    let worst = (1..h.t_s.len())
        .map(|i| {
            let d = h.wheel_displacement_m[i] - h.rail_displacement_m[i] - h.flat_drop_m[i] + h.rail_height_m[i];
            (d - h.hertz_deflection_m[i]).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-15, "{worst:e}");
    let rms = (h.rail_height_m.iter().map(|x| x * x).sum::<f64>() / h.t_s.len() as f64).sqrt();
    assert!(rms > 2e-6 && rms < 2e-5, "rms η {rms:e} m");
    let (b, _, _) = run(r#", "rail_roughness": "iso3095", "speed_m_s": 40, "roughness_seed": 2"#);
    assert!((a.summary.max_force_n - b.summary.max_force_n).abs() > 10.0, "two seeds, two rails");
    let literal = wheelflat_core::solve(&p, &m.with_solver(wheelflat_core::SolverMethod::Literal)).unwrap();
    let d = (literal.summary.max_force_n / a.summary.max_force_n - 1.0).abs();
    assert!(d < 1e-4, "fast and literal differ by {d:e}");
    // At 20 m/s every ISO 3095 band is resolved: the shortest line is in the 3.15 mm band.
    let (c, _, _) = run(r#", "rail_roughness": "iso3095", "speed_m_s": 20"#);
    assert!((0.00281..0.00283).contains(&c.summary.roughness_shortest_wavelength_m));
    // A smooth rail says NaN.
    assert!(run(r#", "rail_roughness": "none""#).0.summary.roughness_shortest_wavelength_m.is_nan());
}

#[test]
fn a_dipped_weld_is_seen_at_the_contact_and_idle_spans_skip_only_the_smooth_rail() {
    let case = Case::from_json_str(
        r#"{"flat_shape": "none", "rail_dip_length_m": 0.5, "rail_dip_depth_m": 0.001, "rail_dip_position_m": 5, "speed_m_s": 20, "duration_s": 0.375}"#,
    )
    .unwrap();
    let (p, m) = case.resolve().unwrap();
    let e = p.excitation();
    assert_eq!(e.rail_height_at(5.25), -0.001);
    assert_eq!(e.rail_height_at(4.99), 0.0);
    assert!(e.quiet_between(0.1, 0.2, 20.0) && !e.quiet_between(0.2, 0.26, 20.0));
    let fast = wheelflat_core::solve(&p, &m).unwrap();
    let literal = wheelflat_core::solve(&p, &m.with_solver(wheelflat_core::SolverMethod::Literal)).unwrap();
    assert!(fast.solved_steps < literal.solved_steps, "the fast method skips the smooth rail before the weld");
    let d = (literal.summary.max_force_n / fast.summary.max_force_n - 1.0).abs();
    assert!(d < 1e-4, "{d:e}");
}

#[test]
fn the_bundled_spectrum_and_filter_are_the_reference_tables() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for (bundled, reference) in [("iso3095.csv", "spectrum.csv"), ("cnossos_contact_filter.csv", "contact_filter.csv")]
    {
        let a = std::fs::read(root.join("src/excitation/data").join(bundled)).unwrap();
        let b = std::fs::read(root.join("../../tests/data/reference/irregularity").join(reference)).unwrap();
        assert_eq!(a, b, "{bundled} is a copy of {reference}");
    }
}

/// A plan is per track and speed: the excitation is the problem's, so one cache serves every seed
/// and never gives one seed's result for another's.
#[test]
fn one_cache_serves_every_seed_and_keeps_them_apart() {
    let cache = wheelflat_core::GreenCache::new();
    let run = |seed: u64| {
        let json = format!(
            r#"{{"flat_shape": "none", "rail_roughness": "iso3095", "duration_s": 0.25, "speed_m_s": 30, "roughness_seed": {seed}}}"#
        );
        let (p, m) = Case::from_json_str(&json).unwrap().resolve().unwrap();
        let plan = cache.plan(&p, &m);
        let s = wheelflat_core::solve_summary(&p, &m, &plan).unwrap();
        let bits = |s: &wheelflat_core::Summary| s.values().map(f64::to_bits);
        assert_eq!(
            bits(&s),
            bits(&wheelflat_core::solve(&p, &m).unwrap().summary),
            "the cached plan gives the run's own result"
        );
        s
    };
    let (a, b, a2) = (run(11), run(12), run(11));
    assert_eq!(cache.track_builds(), 1);
    assert!(a.max_force_n != b.max_force_n && a.min_force_n != b.min_force_n);
    assert_eq!(a.max_force_n.to_bits(), a2.max_force_n.to_bits());
}

/// A table loaded once is handed to another case of the same file (a study's points share it);
/// another file's table is refused, naming both files; a parameter that names no file is refused.
#[test]
fn a_loaded_table_is_shared_only_with_a_case_of_the_same_file() {
    let text = "x_m,rail_height_m\n1,0\n1.1,-1e-4\n1.2,0\n";
    let mut a = Case::from_json_str(r#"{"rail_profile_file": "a.csv"}"#).unwrap();
    a.load_file("rail_profile_file", text).unwrap();
    let table = a.loaded_table("rail_profile_file").unwrap();
    let mut same = Case::from_json_str(r#"{"rail_profile_file": "a.csv", "speed_m_s": 30}"#).unwrap();
    same.put_table("rail_profile_file", table.clone()).unwrap();
    assert_eq!(same.resolve().unwrap().0.excitation().rail_height_at(1.1), -1e-4);
    let mut other = Case::from_json_str(r#"{"rail_profile_file": "b.csv"}"#).unwrap();
    let e = other.put_table("rail_profile_file", table.clone()).unwrap_err().to_string();
    assert!(e.contains("`rail_profile_file`") && e.contains("b.csv") && e.contains("another file, `a.csv`"), "{e}");
    let e = Case::default().put_table("rail_roughness", table).unwrap_err().to_string();
    assert!(e.contains("names no file"), "{e}");
}
