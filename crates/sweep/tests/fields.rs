//! A study's `fields`: the track loads no named field reads are not computed (NaN in the table),
//! and every field computed is the same to the bit as without `fields`.

use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{sweep_table, Control};
use wheelflat_sweep::table::{Column, Table};

/// 6 short runs (2 pads × 3 speeds).
fn study(fields: &str) -> Study {
    Study::from_json_str(&format!(
        r#"{{"name": "fields", "base": {{"duration_s": 0.15, "first_flat_time_s": 0.05}},
        "grid": {{"pad_stiffness_n_m2": [2e8, 8e8], "speed_m_s": [10, 25, 40]}}{fields}}}"#
    ))
    .unwrap()
}

fn column<'a>(table: &'a Table, name: &str) -> &'a [f64] {
    match table.column(name) {
        Some(Column::F64(v)) => v,
        _ => panic!("no float column {name}"),
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn fields_leave_out_the_loads_no_field_reads_and_keep_the_others_bit_for_bit() {
    let all = sweep_table(&study(""), Control::default()).unwrap();
    let force_only =
        sweep_table(&study(r#", "fields": ["peak_force_n", "loss_of_contact_s"]"#), Control::default()).unwrap();
    let pad_only = sweep_table(&study(r#", "fields": ["peak_pad_force_n_m"]"#), Control::default()).unwrap();
    assert_eq!(all.rows(), 6);
    // Every point has its loads without `fields` (the continuous track: no sleepers' forces).
    for name in ["peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m"] {
        assert!(column(&all, name).iter().all(|x| x.is_finite() && *x > 0.0), "{name}");
    }
    // The contact force's fields come with every run, the same to the bit.
    for name in
        ["peak_force_n", "time_of_peak_s", "first_impact_peak_n", "max_force_n", "min_force_n", "dynamic_factor"]
    {
        assert_eq!(bits(column(&force_only, name)), bits(column(&all, name)), "{name}");
        assert_eq!(bits(column(&pad_only, name)), bits(column(&all, name)), "{name}");
    }
    // A load no field reads is NaN; a load named is the same to the bit.
    for name in ["peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m"] {
        assert!(column(&force_only, name).iter().all(|x| x.is_nan()), "{name}");
    }
    assert_eq!(bits(column(&pad_only, "peak_pad_force_n_m")), bits(column(&all, "peak_pad_force_n_m")));
    assert!(column(&pad_only, "peak_bending_moment_nm").iter().all(|x| x.is_nan()));
    assert!(column(&pad_only, "peak_ballast_force_n_m").iter().all(|x| x.is_nan()));
}
