//! Numbers in the core's messages are written as JSON writes them (`Shown`): a tiny speed gives a
//! short message naming the field, the value and the bound, not a 300-digit number.

use wheelflat_core::Case;

fn error(json: &str) -> String {
    Case::from_json_str(json).unwrap().resolve().unwrap_err().to_string()
}

#[test]
fn a_tiny_speed_is_refused_with_short_numbers() {
    // The flat would take 0.072 m / 1e-300 m/s to cross: 7.2·10²⁹⁸ s (in floating point, 7.199999999999999e+298).
    let e = error(r#"{"speed_m_s": 1e-300}"#);
    assert_eq!(
        e,
        "parameter `duration_s` = 1.5: must be at least first_flat_time_s + flat_length_m/speed_m_s = 7.199999999999999e+298 s, \
         so that the flat crosses the contact once"
    );
}

#[test]
fn huge_counts_and_lengths_are_written_short() {
    let e = error(r#"{"wheel_radius_m": 1e300, "flat_length_m": 1e301}"#);
    assert!(e.contains("2πR = 6.283185307179586e+300 m"), "{e}");
    let e = error(r#"{"green_max_frequency_hz": 1e300}"#);
    assert!(e.len() < 200, "{e}");
}
