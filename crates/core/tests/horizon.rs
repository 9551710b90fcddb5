//! Issue 21 §1: the Green's function's horizon and frequency step chosen from the track
//! (`green_horizon_s` and `green_frequency_step_hz` null, the default). The paper's track keeps
//! 60 ms and 10 Hz to the bit; no track of the validated range (docs/numerics.md) is refused at the
//! defaults, on the issue's 72-track grid and the range's corners, at the slowest and fastest
//! speed, with the run's own check (the plan's 24 bay positions on sleepers); an explicit horizon
//! is taken as given, and refused when too short with the value that would do.

use wheelflat_core::cache::{plan_key, track_key, Key};
use wheelflat_core::numerics::{self, tail_limit, tail_ratio};
use wheelflat_core::solver::track_discrete::BAY_POSITIONS;
use wheelflat_core::Case;

fn case(json: &str) -> Case {
    Case::from_json_str(json).unwrap()
}

fn grid_json(rail: &str, support: &str, kr: f64, kb: f64, cb: f64, extra: &str) -> String {
    format!(
        r#"{{"rail_model": "{rail}", "support": "{support}", "pad_stiffness_n_m2": {kr:e},
            "ballast_stiffness_n_m2": {kb:e}, "ballast_damping_n_s_m2": {cb:e}{extra}}}"#
    )
}

/// The run's own tail ratio (the plan's check) at the case's resolved settings and `speed`.
fn run_tail(c: &Case, speed: f64) -> (f64, f64, f64) {
    let (p, m) = c.resolve().unwrap();
    let r = tail_ratio(
        p.track(),
        speed,
        m.time_step_s(),
        m.green_horizon_s(),
        m.green_max_frequency_hz(),
        m.green_frequency_step_hz(),
        BAY_POSITIONS,
    )
    .unwrap();
    (r, tail_limit(p.track()), m.green_horizon_s())
}

/// The paper's track on either rail and support resolves to exactly the settings it had before
/// they were chosen, and the summary's echo shows them.
#[test]
fn the_papers_track_keeps_60_ms_and_10_hz_to_the_bit() {
    for (rail, support) in
        [("euler", "continuous"), ("timoshenko", "continuous"), ("euler", "discrete"), ("timoshenko", "discrete")]
    {
        let c = case(&format!(r#"{{"rail_model": "{rail}", "support": "{support}"}}"#));
        assert_eq!((c.green_horizon_s, c.green_frequency_step_hz), (None, None));
        let (_, m) = c.resolve().unwrap();
        assert_eq!(m.green_horizon_s().to_bits(), 0.06_f64.to_bits(), "{rail} {support}");
        assert_eq!(m.green_frequency_step_hz().to_bits(), 10.0_f64.to_bits(), "{rail} {support}");
        let echo = c.to_json();
        assert_eq!(
            (echo["green_horizon_s"].as_f64(), echo["green_frequency_step_hz"].as_f64()),
            (Some(0.06), Some(10.0))
        );
    }
    // null is the default; the table says so.
    let null = case(r#"{"green_horizon_s": null, "green_frequency_step_hz": null}"#);
    assert_eq!(null, Case::default());
    let info = Case::PARAMETERS.iter().find(|p| p.name == "green_horizon_s").unwrap();
    assert_eq!(info.default_json(), serde_json::Value::Null);
    assert!(info.meaning().contains("automatically"), "{}", info.meaning());
}

/// The continuous half of the issue's grid (3 pads × 3 ballast stiffnesses × 2 ballast dampings ×
/// 2 rails): 14 of the 36 tracks are refused at 60 ms (the run's check, at 1 m/s); at the
/// automatic settings none is, at 1, 20 and 40 m/s, and each of those 14 takes 0.12 s at 5 Hz.
#[test]
fn no_continuous_track_of_the_grid_is_refused_at_the_defaults() {
    let mut refused_at_60_ms = 0;
    for rail in ["euler", "timoshenko"] {
        for kr in [1e8, 4e8, 1e9] {
            for kb in [1e8, 2.57e8, 5e8] {
                for cb in [2e4, 1.17e5] {
                    let json = grid_json(rail, "continuous", kr, kb, cb, "");
                    let pinned = case(&grid_json(rail, "continuous", kr, kb, cb, r#", "green_horizon_s": 0.06"#));
                    let (at_60, limit, _) = run_tail(&pinned, 1.0);
                    let auto = case(&json);
                    let (_, m) = auto.resolve().unwrap();
                    if at_60 > limit {
                        refused_at_60_ms += 1;
                        assert_eq!((m.green_horizon_s(), m.green_frequency_step_hz()), (0.12, 5.0), "{json}");
                    }
                    for v in [1.0, 20.0, 40.0] {
                        let (r, limit, t) = run_tail(&auto, v);
                        assert!(r <= 0.5 * limit, "{json} at {v} m/s: {r} at T = {t}");
                    }
                }
            }
        }
    }
    assert_eq!(refused_at_60_ms, 14);
}

/// The discrete half of the grid, on one rail: the run's check at 1 m/s (where the tails are
/// largest) at the automatic settings, within the limit on every track.
fn no_discrete_track_of_the_grid_is_refused(rail: &str) -> Vec<(String, f64, f64)> {
    let mut out = Vec::new();
    for kr in [1e8, 4e8, 1e9] {
        for kb in [1e8, 2.57e8, 5e8] {
            for cb in [2e4, 1.17e5] {
                let json = grid_json(rail, "discrete", kr, kb, cb, "");
                let (r, limit, t) = run_tail(&case(&json), 1.0);
                assert!(r <= limit, "{json}: {r} at T = {t}");
                out.push((json, r, t));
            }
        }
    }
    out
}

#[test]
fn no_discrete_euler_track_of_the_grid_is_refused_at_the_defaults() {
    let tracks = no_discrete_track_of_the_grid_is_refused("euler");
    // The lighter ballast damping takes 0.12 s (but where the pad is soft and the ballast stiff).
    let long = tracks.iter().filter(|(_, _, t)| *t == 0.12).count();
    assert_eq!(long, 7);
    let worst = tracks.iter().map(|(_, r, _)| *r).fold(0.0, f64::max);
    assert!(worst < 0.02, "{worst}");
}

#[test]
fn no_discrete_timoshenko_track_of_the_grid_is_refused_at_the_defaults() {
    let tracks = no_discrete_track_of_the_grid_is_refused("timoshenko");
    let long = tracks.iter().filter(|(_, _, t)| *t == 0.12).count();
    assert_eq!(long, 10);
    let worst = tracks.iter().map(|(_, r, _)| *r).fold(0.0, f64::max);
    assert!(worst < 0.025, "{worst}");
}

/// The corners of the validated range on sleepers with the stiffest pad at the fastest speed, and the spacing's corners
/// (0.55 and 0.65 m) on the stiffest pad with the Timoshenko rail (the largest ringing) at both
/// speeds.
#[test]
fn the_corners_on_sleepers_are_accepted_at_40_m_s_and_the_spacings_at_both_ends() {
    for rail in ["euler", "timoshenko"] {
        // The stiffest pad rings the most between sleepers (the softest is checked at 1 m/s).
        let kr = 1e9;
        for kb in [1e8, 5e8] {
            for cb in [2e4, 1.17e5] {
                let json = grid_json(rail, "discrete", kr, kb, cb, "");
                let (r, limit, t) = run_tail(&case(&json), 40.0);
                assert!(r <= limit, "{json} at 40 m/s: {r} at T = {t}");
            }
        }
    }
    for d in [0.55, 0.65] {
        for cb in [2e4, 1.17e5] {
            let json = grid_json("timoshenko", "discrete", 1e9, 1e8, cb, &format!(r#", "sleeper_spacing_m": {d}"#));
            for v in [1.0, 40.0] {
                let (r, limit, t) = run_tail(&case(&json), v);
                assert!(r <= limit, "{json} at {v} m/s: {r} at T = {t}");
            }
        }
    }
}

/// The issue's refused case: accepted at the defaults (0.12 s, 5 Hz); pinned to 60 ms it is refused
/// as before, and the message names what would do.
#[test]
fn the_issues_refused_case_runs_at_the_defaults_and_its_refusal_names_the_horizon() {
    let json = r#"{"speed_m_s": 35.7, "flat_length_m": 0.0996, "flat_depth_m": 0.001058, "static_load_n": 63100,
        "pad_stiffness_n_m2": 7.89e8, "rail_model": "timoshenko", "support": "discrete",
        "sleeper_spacing_m": 0.6326, "sleeper_offset_m": 0.5016, "duration_s": 0.3"#;
    let auto = case(&format!("{json}}}"));
    let (r, limit, t) = run_tail(&auto, 35.7);
    assert_eq!(t, 0.12);
    assert!(r <= limit, "{r}");
    let echo = auto.to_json();
    assert_eq!((echo["green_horizon_s"].as_f64(), echo["green_frequency_step_hz"].as_f64()), (Some(0.12), Some(5.0)));
    let pinned = case(&format!(r#"{json}, "green_horizon_s": 0.06}}"#));
    let (p, m) = pinned.resolve().unwrap();
    assert_eq!((m.green_horizon_s(), m.green_frequency_step_hz()), (0.06, 10.0));
    let err = wheelflat_core::solve(&p, &m).unwrap_err();
    let text = err.to_string();
    assert_eq!(err.field(), Some("green_horizon_s"), "{text}");
    // The ratio is of the kernel's tabulated values: by the corrected quadrature (the default) those
    // are the exact taps' (each frequency weighted by the hat), 3.15%; by the product rule the
    // samples, the issue's 3.11%.
    assert!(text.contains("green_horizon_s") && text.contains("3.15%"), "{text}");
    assert!(text.contains("raise it to 0.12 s with green_frequency_step_hz 5 Hz"), "{text}");
    let product = case(&format!(r#"{json}, "green_horizon_s": 0.06, "time_quadrature": "product"}}"#));
    let (p, m) = product.resolve().unwrap();
    let text = wheelflat_core::solve(&p, &m).unwrap_err().to_string();
    assert!(text.contains("3.11%") && text.contains("raise it to 0.12 s"), "{text}");
}

/// An explicit horizon is the run's, the step derived from it unless given (never coarser than
/// 10 Hz); an explicit step too coarse for the automatic horizon is refused by its own name.
#[test]
fn explicit_settings_are_taken_as_given() {
    let light = r#""ballast_damping_n_s_m2": 2e4, "ballast_stiffness_n_m2": 1e8"#;
    let m = |json: &str| case(json).resolve().map(|(_, m)| (m.green_horizon_s(), m.green_frequency_step_hz()));
    assert_eq!(m(&format!("{{{light}}}")).unwrap(), (0.12, 5.0));
    assert_eq!(m(&format!(r#"{{{light}, "green_horizon_s": 0.06}}"#)).unwrap(), (0.06, 10.0));
    assert_eq!(m(&format!(r#"{{{light}, "green_horizon_s": 0.03}}"#)).unwrap(), (0.03, 10.0));
    assert_eq!(m(&format!(r#"{{{light}, "green_horizon_s": 0.24}}"#)).unwrap(), (0.24, 2.5));
    assert_eq!(m(&format!(r#"{{{light}, "green_frequency_step_hz": 4}}"#)).unwrap(), (0.12, 4.0));
    let err = m(&format!(r#"{{{light}, "green_frequency_step_hz": 10}}"#)).unwrap_err().to_string();
    assert!(err.contains("green_frequency_step_hz") && err.contains("0.12 s"), "{err}");
    let err = m(r#"{"green_horizon_s": -1}"#).unwrap_err().to_string();
    assert!(err.contains("green_horizon_s") && err.contains("null for the automatic choice"), "{err}");
    // Pinned too short on the continuous foundation: refused, naming the automatic choice.
    let (p, mm) = case(&format!(r#"{{{light}, "green_horizon_s": 0.06, "duration_s": 0.2}}"#)).resolve().unwrap();
    let text = wheelflat_core::solve(&p, &mm).unwrap_err().to_string();
    assert!(text.contains("raise it to 0.12 s with green_frequency_step_hz 5 Hz (the automatic choice"), "{text}");
}

/// The cache keys follow the resolved settings: an automatic and an explicit case with the same
/// values share their plans; a track that takes a longer horizon has its own grid.
#[test]
fn the_cache_keys_on_the_resolved_settings() {
    let (p, auto) = case("{}").resolve().unwrap();
    let (_, explicit) = case(r#"{"green_horizon_s": 0.06, "green_frequency_step_hz": 10}"#).resolve().unwrap();
    assert_eq!(plan_key(&p, &auto), plan_key(&p, &explicit));
    let (q, light) = case(r#"{"ballast_damping_n_s_m2": 2e4, "ballast_stiffness_n_m2": 1e8}"#).resolve().unwrap();
    assert_eq!(track_key(&q, &light).green_frequency_step_hz, 5.0);
    assert_ne!(Key::of(&track_key(&q, &light)), Key::of(&track_key(&q, &auto)));
    // The choice does not depend on the speed: one horizon and step per track (f_max is chosen by
    // speed, 20 kHz from 30 m/s: the step divides both).
    for v in [1.0, 15.0, 40.0] {
        let (_, m) =
            case(&format!(r#"{{"ballast_damping_n_s_m2": 2e4, "ballast_stiffness_n_m2": 1e8, "speed_m_s": {v}}}"#))
                .resolve()
                .unwrap();
        assert_eq!(
            (m.green_horizon_s(), m.green_frequency_step_hz()),
            (light.green_horizon_s(), light.green_frequency_step_hz())
        );
    }
    assert_eq!(numerics::automatic_horizon(q.track(), 10_000.0).unwrap().green_horizon_s, 0.12);
}
