//! Throwaway probe for the fast track convolution (not for commit).
use std::time::Instant;
use wheelflat_core::solver::track_fast::{FastTrack, FitSettings};
use wheelflat_core::*;

fn moving_for(json: &str) -> (Problem, Method, MovingGreen) {
    let (p, m) = Case::from_json_str(json).unwrap().resolve().unwrap();
    let g = TrackGreen::new(&p.track, m.green_max_frequency_hz, m.green_frequency_step_hz);
    let mv = g.moving(p.speed_m_s, m.time_step_s, m.green_horizon_s);
    (p, m, mv)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn env(name: &str, d: f64) -> f64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(d)
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or("fit".into());
    let mut s = FitSettings::default();
    s.head = env("H", s.head as f64) as usize;
    s.tolerance = env("TOL", s.tolerance);
    s.max_terms = env("MMAX", s.max_terms as f64) as usize;
    s.lag_pairs = env("PAIRS", s.lag_pairs as f64) as usize;
    s.ls_stride = env("LSS", s.ls_stride as f64) as usize;
    s.rows = env("ROWS", s.rows as f64) as usize;
    let speeds = [1.0, 2.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 40.0];
    let pads = [2e8, 4e8];
    match mode.as_str() {
        "fit" => {
            for &kr in &pads {
                for &v in &speeds {
                    let (_, _, mv) = moving_for(&format!(r#"{{"speed_m_s": {v}, "pad_stiffness_n_m2": {kr}}}"#));
                    let mut times = vec![];
                    let mut ft = None;
                    for _ in 0..(env("REPS", 5.0) as usize) {
                        let t0 = Instant::now();
                        ft = Some(FastTrack::with_settings(&mv, &s));
                        times.push(t0.elapsed().as_secs_f64());
                    }
                    let ft = ft.unwrap();
                    match ft.fit() {
                        Ok(r) => println!(
                            "kr {kr:.0e} V {v:>4}: real {:>2} pairs {:>2} grow {} l1 {:.2e} round {:.1e} max {:.2e} sum {:.2e} |z|max {:.6} sv {:.1e} trials {} fit {:.3} ms",
                            r.real_poles, r.complex_pairs, r.growing_poles, r.l1_error, r.rounding_bound, r.max_tap_error, r.sum_error, r.max_modulus, r.singular_ratio, r.trials, 1e3 * median(times)
                        ),
                        Err(why) => println!("kr {kr:.0e} V {v:>4}: FALLBACK {why}  fit {:.3} ms", 1e3 * median(times)),
                    }
                }
            }
        }
        "dump" => { for v in [1.0, 15.0, 40.0] { println!("V {v}"); dump(v); } }
        _ => panic!("mode"),
    }
}

#[allow(dead_code)]
pub fn dump(v: f64) {
    let (_, _, mv) = moving_for(&format!(r#"{{"speed_m_s": {v}}}"#));
    let pk = mv.peak();
    let n = mv.samples.len();
    for j in [0usize, 1, 2, 4, 8, 9, 16, 32, 64, 128, 256, 512, 750, 1000, 1200, 1300, 1400, 1450, 1480, 1490, 1495, 1500] {
        if j < n { println!("h[{j}]/peak = {:.3e}", mv.samples[j] / pk); }
    }
    let s: f64 = mv.samples.iter().sum();
    println!("sum/peak {:.3}", s / pk);
}
