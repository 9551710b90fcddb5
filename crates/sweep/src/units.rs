//! How a parameter or summary field is shown on a chart: its name in words and a readable unit.
//!
//! Names carry their SI unit as a suffix (`speed_m_s`, `static_load_n`, `flat_length_m`); the
//! unit is read from the suffix, so fields added later are shown without a change here. Forces are
//! shown in kN, stiffnesses per metre in MN/m², flat sizes in mm, short times in ms.

/// A display unit: shown value = SI value × `scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The name in words (`flat length`).
    pub words: String,
    /// The unit as shown (`mm`), empty for a dimensionless number.
    pub unit: String,
    /// The factor from the SI value to the shown value.
    pub scale: f64,
}

impl Unit {
    /// The axis description: `flat length (mm)`.
    pub fn label(&self) -> String {
        if self.unit.is_empty() {
            self.words.clone()
        } else {
            format!("{} ({})", self.words, self.unit)
        }
    }

    /// A value in this unit with its unit: `350 kN`.
    pub fn show(&self, si: f64) -> String {
        let v = self.scale * si;
        let text = format_number(v);
        if self.unit.is_empty() {
            text
        } else {
            format!("{text} {}", self.unit)
        }
    }
}

/// Up to 4 significant digits, no trailing zeros: 350, 0.05, 1.25e-6.
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e6).contains(&v.abs()) {
        return format!("{v:.3e}").replace(".000e", "e").replace("00e", "e").replace("0e", "e");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The suffixes understood, longest first: (suffix, shown unit, scale from SI).
const SUFFIXES: [(&str, &str, f64); 14] = [
    ("_n_s_m2", "kN·s/m²", 1e-3),
    ("_n_s_m", "kN·s/m", 1e-3),
    ("_n_m1_5", "N/m^1.5", 1.0),
    ("_n_m2", "MN/m²", 1e-6),
    ("_n_m", "kN/m", 1e-3),
    ("_kg_m", "kg/m", 1.0),
    ("_m_s", "m/s", 1.0),
    ("_nm", "kN·m", 1e-3),
    ("_m4", "m⁴", 1.0),
    ("_hz", "Hz", 1.0),
    ("_pa", "GPa", 1e-9),
    ("_kg", "kg", 1.0),
    ("_n", "kN", 1e-3),
    ("_m", "m", 1.0),
];

/// The display unit of a parameter or summary field.
///
/// ```
/// let u = wheelflat_sweep::units::unit("flat_length_m");
/// assert_eq!((u.label(), u.show(0.06)), ("flat length (mm)".to_string(), "60 mm".to_string()));
/// assert_eq!(wheelflat_sweep::units::unit("peak_force_n").show(350e3), "350 kN");
/// ```
pub fn unit(name: &str) -> Unit {
    let words = |stem: &str| stem.replace('_', " ");
    // Flat sizes and wheel radius read best in mm; times of a run in s, contact losses in ms.
    match name {
        "flat_length_m" | "flat_depth_m" | "wheel_radius_m" => {
            return Unit { words: words(&name[..name.len() - 2]), unit: "mm".into(), scale: 1e3 }
        }
        "loss_of_contact_s" | "time_step_s" | "green_horizon_s" => {
            return Unit { words: words(&name[..name.len() - 2]), unit: "ms".into(), scale: 1e3 }
        }
        _ => {}
    }
    for (suffix, shown, scale) in SUFFIXES {
        if let Some(stem) = name.strip_suffix(suffix) {
            return Unit { words: words(stem), unit: shown.into(), scale };
        }
    }
    if let Some(stem) = name.strip_suffix("_s") {
        return Unit { words: words(stem), unit: "s".into(), scale: 1.0 };
    }
    Unit { words: words(name), unit: String::new(), scale: 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_from_suffixes() {
        assert_eq!(unit("speed_m_s").label(), "speed (m/s)");
        assert_eq!(unit("pad_stiffness_n_m2").show(4e8), "400 MN/m²");
        assert_eq!(unit("pad_damping_n_s_m2").show(9e4), "90 kN·s/m²");
        assert_eq!(unit("loss_of_contact_s").show(0.00315), "3.15 ms");
        assert_eq!(unit("peak_bending_moment_nm").label(), "peak bending moment (kN·m)");
        assert_eq!(unit("dynamic_factor").label(), "dynamic factor");
        assert_eq!(unit("time_of_peak_s").label(), "time of peak (s)");
        assert_eq!(format_number(1.25e-6), "1.25e-6");
        assert_eq!(format_number(17.25), "17.25");
        assert_eq!(format_number(17.123456), "17.12");
    }
}
