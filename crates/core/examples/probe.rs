use wheelflat_core::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args.get(1).cloned().unwrap_or("{}".into());
    let case = Case::from_json_str(&json).unwrap();
    let (p, m) = case.resolve().unwrap();
    let t0 = std::time::Instant::now();
    let g = TrackGreen::new(&p.track, m.green_max_frequency_hz, m.green_frequency_step_hz);
    let t1 = t0.elapsed();
    let mut peak = 0.0f64; let mut tp = 0.0; let mut after = 0.0f64;
    for k in 0..2500 { let t = k as f64 * 4e-5; let v = g.green(0.0, t); if v.abs() > peak { peak = v.abs(); tp = t; } if t > 0.06 { after = after.max(v.abs()); } }
    println!("green peak {:.4e} at {:.5} s; after 60ms max {:.3e} ({:.4}%), build {:?}", peak, tp, after, 100.0*after/peak, t1);
    let t0 = std::time::Instant::now();
    let mv = g.moving(p.speed_m_s, m.time_step_s, m.green_horizon_s);
    println!("moving {:?} peak {:.4e} tail {:.3e}", t0.elapsed(), mv.peak(), mv.tail_ratio());
    for k in [1500usize, 1750, 2000, 2125, 2250, 2375, 2450, 2499] { println!("g({:.4}) = {:.3e}", k as f64*4e-5, g.green(0.0, k as f64*4e-5)); }
    println!("static deflection {:.6e}", p.track.static_deflection(p.vehicle.static_load_n));
    let t0 = std::time::Instant::now();
    let s = solve_with(&p, &m, &g).unwrap();
    println!("solve {:?}", t0.elapsed());
    println!("{}", serde_json::to_string(&s.summary).unwrap());
    let n = s.history.t_s.len();
    let i = ((p.flat.first_time_s - 0.001)/m.time_step_s) as usize;
    { let h = &s.history; let mut i = 1; while i < n { if h.contact_force_n[i] == 0.0 { let a = i; while i < n && h.contact_force_n[i] == 0.0 { i += 1; } println!("zero run {:.5}..{:.5} ({} samples)", h.t_s[a], h.t_s[i-1], i-a); } i += 1; } }
    println!("P at {} = {}, w = {:.6e}", s.history.t_s[i.min(n-1)], s.history.contact_force_n[i.min(n-1)], s.history.rail_displacement_m[i.min(n-1)]);
}
#[allow(dead_code)]
fn unused() {}
