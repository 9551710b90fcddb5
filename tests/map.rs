//! Peak-force maps through the binary: one cell per grid point with the right colour, cell edges
//! half way between uneven grid values, contours exactly where a linear field crosses the level,
//! the map `sweep` writes by itself, small multiples, and refusals (exit 2).

mod common;
use common::*;
use std::collections::HashMap;
use std::path::Path;
use wheelflat_sweep::table::{read_parquet, write_parquet, Table};

/// The attributes of one SVG element written on one line.
fn attrs(line: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let mut rest = line;
    while let Some(eq) = rest.find("=\"") {
        let name = rest[..eq].rsplit([' ', '<']).next().unwrap().to_string();
        let after = &rest[eq + 2..];
        let end = after.find('"').unwrap();
        out.insert(name, after[..end].to_string());
        rest = &after[end + 1..];
    }
    out
}

/// Every element of `class` (one per line).
fn elements(svg: &str, class: &str) -> Vec<HashMap<String, String>> {
    let tag = format!("class=\"{class}\"");
    svg.lines().filter(|l| l.contains(&tag)).map(attrs).collect()
}

fn num(a: &HashMap<String, String>, k: &str) -> f64 {
    a[k].parse().unwrap_or_else(|_| panic!("{k} = {}", a[k]))
}

/// A synthetic sweep table: an uneven speed grid × flat lengths (× loads), peak force linear in
/// both, and one failed point.
fn synthetic(dir: &Path, speeds: &[f64], lengths: &[f64], loads: &[f64]) -> std::path::PathBuf {
    let study = serde_json::json!({"name": "synthetic", "grid": {
        "static_load_n": loads, "speed_m_s": speeds, "flat_length_m": lengths}});
    let (mut p, mut v, mut l, mut f, mut st) = (vec![], vec![], vec![], vec![], vec![]);
    for &load in loads {
        for &speed in speeds {
            for &length in lengths {
                p.push(load);
                v.push(speed);
                l.push(length);
                f.push(field(speed, length) + load);
                st.push(if speed == speeds[1] && length == lengths[0] { "failed" } else { "ok" }.to_string());
            }
        }
    }
    let mut t = Table::new();
    t.push_f64("static_load_n", p);
    t.push_f64("speed_m_s", v);
    t.push_f64("flat_length_m", l);
    t.push_f64("peak_force_n", f);
    t.push_str("status", st);
    let path = dir.join("peaks.parquet");
    write_parquet(&path, &t, &[("wheelflat.study".to_string(), study.to_string())], 1000).unwrap();
    path
}

fn field(speed: f64, length: f64) -> f64 {
    5000.0 * speed + 3.0e6 * length
}

/// The linear map from values to pixels fitted through the cell edges of one axis, and the
/// largest misfit (px): cell edges are half way between the grid values.
fn fit_edges(values: &[f64], cells: &[(f64, f64, f64)]) -> ((f64, f64), f64) {
    // (value, low pixel edge, high pixel edge) per cell.
    let mut points = Vec::new();
    for &(v, a, b) in cells {
        let i = values.iter().position(|x| *x == v).unwrap();
        if i > 0 {
            points.push((0.5 * (values[i - 1] + values[i]), a));
        }
        if i + 1 < values.len() {
            points.push((0.5 * (values[i] + values[i + 1]), b));
        }
    }
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let offset = my - slope * mx;
    let misfit = points.iter().map(|p| (offset + slope * p.0 - p.1).abs()).fold(0.0, f64::max);
    ((offset, slope), misfit)
}

#[test]
fn cells_colours_edges_and_contours_of_a_known_field() {
    let tmp = tempfile::tempdir().unwrap();
    let speeds = [2.0, 3.0, 5.0, 9.0, 10.0, 16.0];
    let lengths = [0.02, 0.03, 0.05, 0.1];
    let peaks = synthetic(tmp.path(), &speeds, &lengths, &[0.0]);
    let out = tmp.path().join("m.svg");
    let level = 150_000.0;
    let stdout = ok(&[
        "map",
        &s(&peaks),
        "--x",
        "speed_m_s",
        "--y",
        "flat_length_m",
        "--levels",
        &format!("{level}"),
        "--out",
        &s(&out),
    ]);
    assert!(stdout.contains("m.svg"));
    let svg = std::fs::read_to_string(&out).unwrap();
    for text in ["speed (m/s)", "flat length (mm)", "peak force (kN)", "150 kN", "no value"] {
        assert!(svg.contains(text), "{text} missing");
    }
    let cells = elements(&svg, "cell");
    assert_eq!(cells.len(), speeds.len() * lengths.len(), "one cell per grid point");
    // Colours: viridis over the finite values, grey for the failed point.
    let ok_values: Vec<f64> = speeds
        .iter()
        .flat_map(|&v| lengths.iter().map(move |&l| (v, l)))
        .filter(|&(v, l)| !(v == speeds[1] && l == lengths[0]))
        .map(|(v, l)| field(v, l))
        .collect();
    let lo = ok_values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ok_values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let cell = |v: f64, l: f64| cells.iter().find(|c| num(c, "data-x") == v && num(c, "data-y") == l).unwrap();
    assert_eq!(cell(2.0, 0.02)["fill"], "#440154", "the lowest value is viridis' dark end");
    assert_eq!(cell(16.0, 0.1)["fill"], "#fee825", "the highest value is viridis' bright end");
    assert_eq!(cell(3.0, 0.02)["fill"], "#d0d0d0", "a failed point is grey");
    assert_eq!(cell(3.0, 0.02)["data-value"], "NaN");
    for (v, l) in [(5.0, 0.05), (9.0, 0.03), (10.0, 0.1)] {
        let c = cell(v, l);
        assert_eq!(num(c, "data-value"), field(v, l));
        let t = (field(v, l) - lo) / (hi - lo);
        assert_eq!(c["fill"], wheelflat_sweep::map::viridis(t), "({v}, {l}) at {t}");
    }
    // Edges half way between the uneven values: one linear pixel map fits every edge.
    let xcells: Vec<(f64, f64, f64)> =
        cells.iter().map(|c| (num(c, "data-x"), num(c, "x"), num(c, "x") + num(c, "width"))).collect();
    let ((x_off, x_slope), x_misfit) = fit_edges(&speeds, &xcells);
    assert!(x_misfit < 0.02, "x edges off by {x_misfit} px");
    // y grows upwards: a cell's top pixel is its high edge.
    let ycells: Vec<(f64, f64, f64)> =
        cells.iter().map(|c| (num(c, "data-y"), num(c, "y") + num(c, "height"), num(c, "y"))).collect();
    let ((y_off, y_slope), y_misfit) = fit_edges(&lengths, &ycells);
    assert!(y_misfit < 0.02, "y edges off by {y_misfit} px");
    // Contours: every segment's ends on the level line (the field is linear, which marching
    // squares reproduces exactly), one segment per grid square the level crosses.
    let contour = elements(&svg, "contour");
    assert_eq!(contour.len(), 1);
    assert_eq!(num(&contour[0], "data-level"), level);
    let d = &contour[0]["d"];
    let mut ends = Vec::new();
    for seg in d.split('M').filter(|x| !x.is_empty()) {
        for p in seg.split('L') {
            let xy: Vec<f64> = p.split(' ').map(|v| v.parse().unwrap()).collect();
            ends.push(((xy[0] - x_off) / x_slope, (xy[1] - y_off) / y_slope));
        }
    }
    for (v, l) in &ends {
        // Half a hundredth of a pixel of rounding is about 30 N here.
        assert!((field(*v, *l) - level).abs() < 100.0, "contour point ({v}, {l}) has {} N", field(*v, *l));
    }
    let mut crossed = 0;
    for i in 0..speeds.len() - 1 {
        for j in 0..lengths.len() - 1 {
            let corners = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
            if corners.iter().any(|&(a, b)| speeds[a] == speeds[1] && lengths[b] == lengths[0]) {
                continue; // a square with a failed corner has no contour
            }
            let f: Vec<f64> = corners.iter().map(|&(a, b)| field(speeds[a], lengths[b])).collect();
            if f.iter().any(|x| *x > level) && f.iter().any(|x| *x <= level) {
                crossed += 1;
            }
        }
    }
    assert!(crossed >= 4);
    assert_eq!(ends.len(), 2 * crossed, "one segment per crossed square");
}

#[test]
fn sweep_writes_the_map_of_its_first_two_numeric_axes() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("study.json");
    std::fs::write(
        &study,
        r#"{"name": "tiny-map", "base": {"flat_shape": "fresh", "flat_passages": 2},
            "grid": {"speed_m_s": [10, 20, 35], "flat_length_m": [0.04, 0.1]},
            "map": {"levels": [300000]}}"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    ok(&["sweep", &s(&study), "--out", &s(&out), "--quiet"]);
    let (peaks, _) = read_parquet(&out.join("peaks.parquet")).unwrap();
    let svg = std::fs::read_to_string(out.join("map.svg")).unwrap();
    let cells = elements(&svg, "cell");
    assert_eq!(cells.len(), 6);
    let (v, l, p) =
        (peaks.f64s("speed_m_s").unwrap(), peaks.f64s("flat_length_m").unwrap(), peaks.f64s("peak_force_n").unwrap());
    let top = (0..6).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
    for r in 0..6 {
        let c = cells.iter().find(|c| num(c, "data-x") == v[r] && num(c, "data-y") == l[r]).unwrap();
        assert_eq!(num(c, "data-value").to_bits(), p[r].to_bits(), "the cell holds the table's value");
        if r == top {
            assert_eq!(c["fill"], "#fee825");
        }
    }
    // The peaks cross 300 kN inside the grid (a 100 mm fresh flat at 35 m/s is far above it, a
    // 40 mm one at 10 m/s far below): the contour is drawn, and labelled.
    assert!(p.iter().any(|x| *x > 3e5) && p.iter().any(|x| *x <= 3e5), "{p:?}");
    let contour = elements(&svg, "contour");
    assert!(contour.len() == 1 && contour[0]["d"].starts_with('M'));
    assert!(svg.contains("300 kN"));
}

#[test]
fn more_axes_give_small_multiples_or_a_refusal_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let two = tmp.path().join("two");
    std::fs::create_dir_all(&two).unwrap();
    let peaks = synthetic(&two, &[2.0, 3.0, 5.0], &[0.02, 0.03], &[0.0, 50_000.0]);
    let out = two.join("m.svg");
    ok(&["map", &s(&peaks), "--x", "speed_m_s", "--y", "flat_length_m", "--out", &s(&out)]);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert_eq!(elements(&svg, "panel").len(), 2);
    assert_eq!(elements(&svg, "cell").len(), 12);
    // One colour scale: the bright end is in the heavier panel only, the dark end in the other.
    let drawn = svg.split("class=\"colour-bar\"").next().unwrap();
    let panels: Vec<&str> = drawn.split("class=\"panel\"").skip(1).collect();
    assert!(panels[0].contains("#440154") && !panels[0].contains("#fee825"));
    assert!(panels[1].contains("#fee825") && !panels[1].contains("#440154"));

    let many = tmp.path().join("many");
    std::fs::create_dir_all(&many).unwrap();
    let loads: Vec<f64> = (0..17).map(|k| 1000.0 * k as f64).collect();
    let peaks = synthetic(&many, &[2.0, 3.0], &[0.02, 0.03], &loads);
    let run = wheelflat(&["map", &s(&peaks), "--x", "speed_m_s", "--y", "flat_length_m"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("static_load_n") && stderr.contains("panels"), "{stderr}");
    for (args, named) in [
        (vec!["--x", "speed_m_s", "--y", "speed_m_s"], "--x and --y"),
        (vec!["--x", "vehicle_model", "--y", "speed_m_s"], "--x vehicle_model"),
        (vec!["--x", "speed_m_s", "--y", "flat_length_m", "--field", "peak_forse_n"], "--field peak_forse_n"),
        (vec!["--x", "speed_m_s", "--y", "flat_length_m", "--levels", "350kN"], "--levels"),
    ] {
        let mut all = vec!["map", peaks.to_str().unwrap()];
        all.extend(args);
        let run = wheelflat(&all);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{all:?}: {stderr}");
        assert!(stderr.contains(named), "{all:?}: {stderr}");
    }
}
