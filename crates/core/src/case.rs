//! The case: one flat set of named parameters, as in docs/model.md.
//!
//! This file is the single source of truth for every parameter's name, type, default (the paper's
//! numerical application) and allowed range. Case files, study files, Parquet columns and the
//! summary's echo all use these names. A [`Case`] is split into the physics ([`Problem`]) and the
//! numerical settings ([`Method`]) by [`Case::resolve`].

use crate::error::{shown_fixed, Error, Result, Shown};
use crate::excitation::roughness::{Roughness, RoughnessSpec, Spectrum};
use crate::excitation::table::{self, FileParam, Table};
use crate::excitation::tread::{Deviation, Outline};
use crate::excitation::{Dip, Excitation, RailIrregularity};
use crate::flat::{Flat, FlatShape};
use crate::problem::{Method, Problem, RunLength, SolverMethod};
use crate::track::{Quadrature, Rail, RailModel, Sleepers, Support, SupportModel, Timoshenko, Track};
use crate::vehicle::{Bogie, FlatWheel, Vehicle, VehicleModel};
use serde_json::{Map, Value};
use std::sync::Arc;

/// g, used only to derive the default body mass from the static load (docs/model.md: g = 10 m/s²).
pub const GRAVITY_M_S2: f64 = 10.0;

/// The largest number of time steps one run may take (it bounds the memory of one history).
pub const MAX_STEPS: f64 = 2.0e7;

/// The most frequency × lag products one speed's moving Green's function may take: 100 times the
/// default (1001 frequencies × 1501 lags), about a tenth of a second.
pub const MAX_GREEN_WORK: f64 = 1.6e8;

/// A parameter value as the JSON files hold it: a number, a name, or null for "use the default".
trait ParamValue: Sized {
    /// What kind of value the parameter takes.
    const KIND: ParameterKind = ParameterKind::Number;
    /// The names a choice takes (none for a number).
    const CHOICES: &'static [&'static str] = &[];
    fn from_json(field: &str, v: &Value) -> Result<Self>;
    fn to_json(&self) -> Value;
}

/// What kind of value a case parameter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterKind {
    /// A number (JSON number; some may be null for a derived default).
    Number,
    /// A whole number (`flat_passages`).
    Integer,
    /// One of a list of names ([`ParameterInfo::choices`]).
    Choice,
    /// A text: the path of a file (relative to the case or study file), or for `rail_roughness`
    /// also a name (`"none"`, `"iso3095"`).
    Text,
}

impl ParameterKind {
    /// `number`, `integer` or `choice`.
    pub fn as_str(self) -> &'static str {
        match self {
            ParameterKind::Number => "number",
            ParameterKind::Integer => "integer",
            ParameterKind::Choice => "choice",
            ParameterKind::Text => "text",
        }
    }
}

/// One case parameter as its one declaration in this file states it ([`Case::PARAMETERS`]). Its
/// allowed range is what [`Case::resolve`] checks and says in its messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParameterInfo {
    /// The parameter's name (as case files and Parquet columns spell it).
    pub name: &'static str,
    /// Its SI unit (`m/s`, `N/m²`), empty for a name or a pure number.
    pub unit: &'static str,
    /// What kind of value it takes.
    pub kind: ParameterKind,
    /// The names it takes, for a choice.
    pub choices: &'static [&'static str],
    /// Its doc comment, one line of text per line of the comment.
    pub doc: &'static str,
}

impl ParameterInfo {
    /// Its default as JSON (null where the default is derived from other parameters).
    pub fn default_json(&self) -> Value {
        Case::default().get(self.name).unwrap_or(Value::Null)
    }

    /// Its doc comment as one line of text.
    pub fn meaning(&self) -> String {
        self.doc.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
    }
}

impl ParamValue for f64 {
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        v.as_f64().ok_or_else(|| Error::invalid(field, v, "expected a number"))
    }
    fn to_json(&self) -> Value {
        serde_json::Number::from_f64(*self).map(Value::Number).unwrap_or(Value::Null)
    }
}

impl ParamValue for Option<f64> {
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        if v.is_null() {
            return Ok(None);
        }
        v.as_f64().map(Some).ok_or_else(|| Error::invalid(field, v, "expected a number, or null for the default"))
    }
    fn to_json(&self) -> Value {
        self.map(|x| x.to_json()).unwrap_or(Value::Null)
    }
}

impl ParamValue for Option<u32> {
    const KIND: ParameterKind = ParameterKind::Integer;
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        if v.is_null() {
            return Ok(None);
        }
        // Accept 4 and 4.0, refuse 4.5 and negatives.
        let allowed = "expected a whole number from 1 to 10000, or null for not set";
        let x = v.as_f64().ok_or_else(|| Error::invalid(field, v, allowed))?;
        if x.fract() != 0.0 || !(1.0..=10000.0).contains(&x) {
            return Err(Error::invalid(field, v, allowed));
        }
        Ok(Some(x as u32))
    }
    fn to_json(&self) -> Value {
        self.map(Value::from).unwrap_or(Value::Null)
    }
}

/// A whole number from 0 up to `max`, as JSON gives it (4 and 4.0 alike).
fn whole(field: &str, v: &Value, max: f64) -> Result<f64> {
    let allowed = format!("expected a whole number from 0 to {max}");
    let x = v.as_f64().ok_or_else(|| Error::invalid(field, v, allowed.clone()))?;
    if x.fract() != 0.0 || !(0.0..=max).contains(&x) {
        return Err(Error::invalid(field, v, allowed));
    }
    Ok(x)
}

impl ParamValue for u32 {
    const KIND: ParameterKind = ParameterKind::Integer;
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        whole(field, v, 10000.0).map(|x| x as u32)
    }
    fn to_json(&self) -> Value {
        Value::from(*self)
    }
}

impl ParamValue for u64 {
    const KIND: ParameterKind = ParameterKind::Integer;
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        // Up to 2^53: every such seed is exact as a JSON number and as a Parquet f64.
        whole(field, v, 9007199254740992.0).map(|x| x as u64)
    }
    fn to_json(&self) -> Value {
        Value::from(*self)
    }
}

impl ParamValue for FileParam {
    const KIND: ParameterKind = ParameterKind::Text;
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        match v.as_str() {
            Some(p) if !p.trim().is_empty() => Ok(FileParam::named(p)),
            _ => Err(Error::invalid(
                field,
                v,
                "expected the path of a CSV file (relative to the case file), or null for none",
            )),
        }
    }
    fn to_json(&self) -> Value {
        self.path.clone().map(Value::String).unwrap_or(Value::Null)
    }
}

/// `rail_roughness`: none, the bundled EN ISO 3095:2013 limit, or a band table from a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum RoughnessChoice {
    /// A smooth rail.
    #[default]
    None,
    /// The EN ISO 3095:2013 limit spectrum (bundled).
    Iso3095,
    /// One-third-octave band levels from a CSV file (`wavelength_m,level_db`).
    File(FileParam),
}

impl ParamValue for RoughnessChoice {
    const KIND: ParameterKind = ParameterKind::Text;
    fn from_json(field: &str, v: &Value) -> Result<Self> {
        match v.as_str() {
            Some("none") => Ok(RoughnessChoice::None),
            Some("iso3095") => Ok(RoughnessChoice::Iso3095),
            Some(p) if !p.trim().is_empty() => Ok(RoughnessChoice::File(FileParam::named(p))),
            _ => Err(Error::invalid(
                field,
                v,
                "expected \"none\", \"iso3095\" or the path of a band table (CSV `wavelength_m,level_db`)",
            )),
        }
    }
    fn to_json(&self) -> Value {
        match self {
            RoughnessChoice::None => Value::from("none"),
            RoughnessChoice::Iso3095 => Value::from("iso3095"),
            RoughnessChoice::File(f) => f.to_json(),
        }
    }
}

/// `contact_filter`: how the contact patch averages the rail roughness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ContactFilter {
    /// The roughness at the contact point.
    #[default]
    None,
    /// The CNOSSOS-EU contact filter for a 100 kN wheel load (Directive (EU) 2021/1226, Table G-2).
    Cnossos,
}

crate::choice::choice_names! { ContactFilter {
    None => "none",
    Cnossos => "cnossos",
} }

/// Implements [`ParamValue`] for a string-valued choice.
macro_rules! choice_param {
    ($t:ty) => {
        impl ParamValue for $t {
            const KIND: ParameterKind = ParameterKind::Choice;
            const CHOICES: &'static [&'static str] = &<$t>::NAMES;
            fn from_json(field: &str, v: &Value) -> Result<Self> {
                let allowed = format!("expected one of {}", <$t>::NAMES.map(|n| format!("\"{n}\"")).join(", "));
                let s = v.as_str().ok_or_else(|| Error::invalid(field, v, allowed.clone()))?;
                <$t>::from_name(s).ok_or_else(|| Error::invalid(field, v, allowed))
            }
            fn to_json(&self) -> Value {
                Value::String(self.name().to_string())
            }
        }
    };
}
choice_param!(VehicleModel);
choice_param!(FlatShape);
choice_param!(SolverMethod);
choice_param!(RailModel);
choice_param!(SupportModel);
choice_param!(FlatWheel);
choice_param!(ContactFilter);
choice_param!(Quadrature);

/// Declares the case struct, its defaults and name-based access from one list.
macro_rules! case_params {
    ($( $(#[doc = $doc:literal])* $name:ident : $t:ty = $default:expr => $unit:literal, )*) => {
        /// One run's parameters, named and defaulted as in docs/model.md.
        ///
        /// Plain data, the settings a user fills in: its fields are public, any values may be set.
        ///
        /// Invariant: a `Case` may hold any values; [`Case::resolve`] checks them all and is the only
        /// way to a [`Problem`] and a [`Method`].
        ///
        /// ```
        /// let case = wheelflat_core::Case::from_json_str(r#"{"speed_m_s": 20.0}"#).unwrap();
        /// assert_eq!(case.speed_m_s, 20.0);
        /// assert_eq!(case.static_load_n, 100_000.0); // the paper's default
        /// ```
        #[derive(Debug, Clone, PartialEq)]
        pub struct Case {
            $( $(#[doc = $doc])* pub $name: $t, )*
        }

        impl Default for Case {
            fn default() -> Self {
                Case { $( $name: $default, )* }
            }
        }

        impl Case {
            /// Every parameter name, in docs/model.md's order.
            pub const NAMES: &'static [&'static str] = &[$( stringify!($name), )*];

            /// Every parameter as declared here, in docs/model.md's order: its name, unit, kind, choices
            /// and doc comment ([`ParameterInfo`]).
            pub const PARAMETERS: &'static [ParameterInfo] = &[$( ParameterInfo {
                name: stringify!($name),
                unit: $unit,
                kind: <$t as ParamValue>::KIND,
                choices: <$t as ParamValue>::CHOICES,
                doc: concat!($( $doc, "\n", )*),
            }, )*];

            /// Sets one parameter from a JSON value; `null` restores the default.
            pub fn set(&mut self, name: &str, value: &Value) -> Result<()> {
                match name {
                    $( stringify!($name) => {
                        self.$name = if value.is_null() { $default } else { <$t as ParamValue>::from_json(name, value)? };
                    } )*
                    _ => return Err(unknown_parameter(name)),
                }
                Ok(())
            }

            /// One parameter as a JSON value (null for an optional parameter left unset).
            pub fn get(&self, name: &str) -> Option<Value> {
                match name {
                    $( stringify!($name) => Some(self.$name.to_json()), )*
                    _ => None,
                }
            }
        }
    };
}

case_params! {
    /// V, the running speed (m/s).
    speed_m_s: f64 = 15.0 => "m/s",
    /// `"vehicle"` (body, suspension and wheel), `"wheel_only"`, or `"bogie"` (two wheels on one
    /// rail under a bogie frame).
    vehicle_model: VehicleModel = VehicleModel::Vehicle => "",
    /// P0, the static wheel load (N).
    static_load_n: f64 = 100_000.0 => "N",
    /// Mw, the wheel mass (kg).
    wheel_mass_kg: f64 = 750.0 => "kg",
    /// Mb, the body mass carried by the wheel (kg); `None` means P0/g − Mw (for the bogie, its
    /// share on this bogie side, 2·P0/g − 2·Mw − Mf).
    body_mass_kg: Option<f64> = None => "kg",
    /// k, the suspension stiffness (N/m).
    suspension_stiffness_n_m: f64 = 1.37e6 => "N/m",
    /// c, the suspension damping (N·s/m).
    suspension_damping_n_s_m: f64 = 9.0e4 => "N·s/m",
    /// R, the wheel radius (m).
    wheel_radius_m: f64 = 0.42 => "m",
    /// E, the rail's Young's modulus (Pa).
    rail_youngs_modulus_pa: f64 = 2.1e11 => "Pa",
    /// I, the rail's second moment of area (m⁴).
    rail_second_moment_m4: f64 = 23.14e-6 => "m⁴",
    /// mr, the rail mass per metre (kg/m).
    rail_mass_kg_m: f64 = 56.0 => "kg/m",
    /// kr, the pad stiffness per metre of rail (N/m²).
    pad_stiffness_n_m2: f64 = 4.0e8 => "N/m²",
    /// cr, the pad damping per metre of rail (N·s/m²).
    pad_damping_n_s_m2: f64 = 9.0e4 => "N·s/m²",
    /// ms, the sleeper mass per metre of rail (kg/m).
    sleeper_mass_kg_m: f64 = 184.0 => "kg/m",
    /// kb, the ballast stiffness per metre of rail (N/m²).
    ballast_stiffness_n_m2: f64 = 2.57e8 => "N/m²",
    /// cb, the ballast damping per metre of rail (N·s/m²).
    ballast_damping_n_s_m2: f64 = 1.17e5 => "N·s/m²",
    /// C_H, the Hertz constant (N/m^1.5).
    hertz_constant_n_m1_5: f64 = 8.4318e10 => "N/m^1.5",
    /// `"rounded"`, `"fresh"`, `"none"` or `"profile"` (the outline from `wheel_profile_file`,
    /// rolled exactly).
    flat_shape: FlatShape = FlatShape::Rounded => "",
    /// 2l, the flat length (m).
    flat_length_m: f64 = 0.072 => "m",
    /// e, the flat depth (m); `None` means 0.6 mm for a rounded flat and R − sqrt(R² − l²) for a fresh one.
    flat_depth_m: Option<f64> = None => "m",
    /// When the wheel first reaches the flat (s).
    first_flat_time_s: f64 = 0.1 => "s",
    /// The simulated time (s), unless `flat_passages` is set.
    duration_s: f64 = 1.5 => "s",
    /// When set, the run lasts until this many flat passages are complete.
    flat_passages: Option<u32> = None => "",
    /// Δt (s); null (the default) means automatic: 40 µs (the paper's), or 20 µs for a tread with
    /// corners (a fresh flat) from 10 m/s on, with the `"corrected"` time quadrature (see
    /// docs/numerics.md).
    time_step_s: Option<f64> = None => "s",
    /// T, the track Green's function horizon (s); null (the default) chooses it from the track,
    /// automatically: 0.06 s for the paper's track (docs/numerics.md#the-horizon-chosen-from-the-track).
    green_horizon_s: Option<f64> = None => "s",
    /// Upper limit of the inverse Fourier integral (Hz); `None` means automatic: 20 kHz from
    /// 30 m/s on with the `"corrected"` time quadrature on a continuous foundation, 10 kHz
    /// otherwise (see docs/numerics.md).
    green_max_frequency_hz: Option<f64> = None => "Hz",
    /// Frequency step of the inverse Fourier integral (Hz); null (the default) derives it from the
    /// horizon, automatically: 0.6/T, at most 10 Hz, dividing `green_max_frequency_hz`.
    green_frequency_step_hz: Option<f64> = None => "Hz",
    /// `"corrected"` (the track's kernels integrated exactly against the force's piecewise-linear
    /// interpolation, and that interpolation's error corrected: see docs/numerics.md) or `"product"`
    /// (the paper's product rule of the sampled kernels, the engine before 0.4.0: +0.5% on the peak
    /// force at 40 m/s).
    time_quadrature: Quadrature = Quadrature::Corrected => "",
    /// `"fast"` or `"literal"` (the paper's algorithm, kept as the reference).
    solver_method: SolverMethod = SolverMethod::Fast => "",
    /// `"euler"` (the paper's rail) or `"timoshenko"` (shear deformation and rotary inertia).
    rail_model: RailModel = RailModel::Euler => "",
    /// G, the rail's shear modulus (Pa; Timoshenko).
    rail_shear_modulus_pa: f64 = 8.1e10 => "Pa",
    /// κ, the rail section's shear coefficient (Timoshenko).
    rail_shear_coefficient: f64 = 0.4 => "",
    /// ρ, the rail steel's density (kg/m³): area mr/ρ, rotary inertia ρI per metre (Timoshenko).
    rail_density_kg_m3: f64 = 7850.0 => "kg/m³",
    /// `"continuous"` (the paper's foundation) or `"discrete"` (a sleeper every `sleeper_spacing_m`).
    support: SupportModel = SupportModel::Continuous => "",
    /// d, the sleeper spacing (m; discrete support).
    sleeper_spacing_m: f64 = 0.6 => "m",
    /// The position of sleeper 0, in [0, spacing): the sleepers are at offset + j·d, the wheel at
    /// x = 0 at t = 0 (m; discrete support).
    sleeper_offset_m: f64 = 0.0 => "m",
    /// a, the bogie's axle spacing: the trailing wheel is at x = V·t − a (m; bogie).
    axle_spacing_m: f64 = 3.0 => "m",
    /// k1, each wheel's primary suspension to the frame (N/m; bogie).
    primary_stiffness_n_m: f64 = 2.4e6 => "N/m",
    /// c1, each wheel's primary damping (N·s/m; bogie).
    primary_damping_n_s_m: f64 = 3.0e4 => "N·s/m",
    /// Mf, the half bogie frame on this rail (kg; bogie).
    bogie_mass_kg: f64 = 2815.0 => "kg",
    /// Jf, the half frame's pitch inertia about its centre (kg·m²; bogie).
    bogie_pitch_inertia_kg_m2: f64 = 4744.0 => "kg·m²",
    /// k2, the secondary suspension between the frame's centre and the body (N/m; bogie).
    secondary_stiffness_n_m: f64 = 0.886e6 => "N/m",
    /// c2, the secondary damping (N·s/m; bogie).
    secondary_damping_n_s_m: f64 = 4.5e4 => "N·s/m",
    /// `"leading"` or `"trailing"`: which wheel of the bogie has the flat (bogie).
    flat_wheel: FlatWheel = FlatWheel::Leading => "",
    /// CSV `angle_rad,radius_deviation_m`: the tread's Δr(θ) over [0, 2π), periodic, linear
    /// between points, θ growing in the direction of rolling (with `flat_shape` = `"profile"`).
    wheel_profile_file: FileParam = FileParam::none() => "",
    /// θ0, the tread angle at the bottom at `first_flat_time_s` (rad).
    wheel_profile_start_rad: f64 = 0.0 => "rad",
    /// n: adds Δr(θ) = A·cos(n·θ) to any shape, a polygonal wheel; 0 is none.
    wheel_polygon_order: u32 = 0 => "",
    /// A, the polygon's amplitude (m).
    wheel_polygon_amplitude_m: f64 = 0.0 => "m",
    /// CSV `x_m,rail_height_m`: the rail head's η(x), positive up, linear between points, 0
    /// outside the table.
    rail_profile_file: FileParam = FileParam::none() => "",
    /// L, the length of a dipped weld or joint (m); 0 is none.
    rail_dip_length_m: f64 = 0.0 => "m",
    /// e, its depth (m): η = −(e/2)(1 − cos(2π(x − x0)/L)) on x0 ≤ x ≤ x0 + L.
    rail_dip_depth_m: f64 = 0.0 => "m",
    /// x0, where it begins (m; the wheel is at x = 0 at t = 0).
    rail_dip_position_m: f64 = 1.0 => "m",
    /// `"none"`, `"iso3095"` (the EN ISO 3095:2013 limit spectrum) or the path of a CSV
    /// `wavelength_m,level_db` (one-third-octave band levels, dB re 1 µm).
    rail_roughness: RoughnessChoice = RoughnessChoice::None => "",
    /// Added to every band level of the roughness (dB).
    rail_roughness_offset_db: f64 = 0.0 => "dB",
    /// Selects the roughness realisation (its random phases): the same bits on every machine.
    roughness_seed: u64 = 0 => "",
    /// `"none"` or `"cnossos"` (the CNOSSOS-EU contact filter for 100 kN, on the band levels).
    contact_filter: ContactFilter = ContactFilter::None => "",
}

/// The automatic `green_max_frequency_hz` below [`AUTO_HIGH_SPEED_M_S`] (Hz): the paper's.
pub const DEFAULT_MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// The automatic `green_max_frequency_hz` from [`AUTO_HIGH_SPEED_M_S`] on (Hz): see
/// [`Case::max_frequency_hz`].
pub const AUTO_MAX_FREQUENCY_HZ: f64 = 20_000.0;

/// The speed from which the automatic `green_max_frequency_hz` is [`AUTO_MAX_FREQUENCY_HZ`] (m/s).
pub const AUTO_HIGH_SPEED_M_S: f64 = 30.0;

/// The automatic `time_step_s` (s): the paper's.
pub const DEFAULT_TIME_STEP_S: f64 = 4.0e-5;

/// The automatic `time_step_s` for a tread with corners (a fresh flat) from
/// [`AUTO_CORNER_SPEED_M_S`] on (s): see [`Case::time_step_s`].
pub const AUTO_CORNER_TIME_STEP_S: f64 = 2.0e-5;

/// The speed from which a tread with corners takes [`AUTO_CORNER_TIME_STEP_S`] and
/// [`AUTO_MAX_FREQUENCY_HZ`] (m/s).
pub const AUTO_CORNER_SPEED_M_S: f64 = 10.0;

/// The default rounded-flat depth when `flat_depth_m` is left out (m).
pub const DEFAULT_ROUNDED_FLAT_DEPTH_M: f64 = 0.0006;

/// The closest of `known` to a misspelt `name`, when one is close.
pub fn suggest(name: &str, known: &[&str]) -> Option<String> {
    known
        .iter()
        .map(|n| (strsim::jaro_winkler(name, n), *n))
        .filter(|(score, _)| *score > 0.85)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, n)| n.to_string())
}

/// The error for a name that is not a case parameter, with a suggestion when one is close.
pub fn unknown_parameter(name: &str) -> Error {
    Error::UnknownParameter { name: name.to_string(), suggestion: suggest(name, Case::NAMES) }
}

/// Turns a serde_json error into the core's error (kept here too: [`crate::json::json_error`]).
pub use crate::json::json_error;

impl Case {
    /// Parses a case from JSON text: one flat object of parameter names, each given once.
    pub fn from_json_str(text: &str) -> Result<Case> {
        let value: Value = crate::json::parse(text)?;
        Case::from_json(&value)
    }

    /// Builds a case from a JSON value: one flat object of parameter names.
    pub fn from_json(value: &Value) -> Result<Case> {
        let map =
            value.as_object().ok_or_else(|| Error::invalid("(case)", value, "expected a JSON object of parameters"))?;
        let mut case = Case::default();
        case.apply(map)?;
        Ok(case)
    }

    /// Sets every parameter of a JSON object, in order; the first bad one is the error.
    pub fn apply(&mut self, map: &Map<String, Value>) -> Result<()> {
        for (name, value) in map {
            self.set(name, value)?;
        }
        Ok(())
    }

    /// The case as a flat JSON object with every parameter, the derived defaults filled in.
    pub fn to_json(&self) -> Map<String, Value> {
        let filled = self.filled();
        Case::NAMES.iter().map(|n| (n.to_string(), filled.get(n).expect("known name"))).collect()
    }

    /// The same case with the derived defaults (body mass, flat depth) written in.
    pub fn filled(&self) -> Case {
        let mut c = self.clone();
        // The wheel-only model has no body: its default mass is shown only where it is a mass.
        let mb = self.body_mass();
        c.body_mass_kg = if mb > 0.0 || self.vehicle_model != VehicleModel::WheelOnly { Some(mb) } else { None };
        // A profile's depth is its outline's: the parameter is not read.
        c.flat_depth_m =
            if self.flat_shape == FlatShape::Profile { self.flat_depth_m } else { Some(self.flat_depth()) };
        // The Green's function's settings as the run takes them (left null if the case is invalid).
        if let Ok((t, df)) = self.validate().and_then(|_| self.green_settings()) {
            c.green_horizon_s = Some(t);
            c.green_frequency_step_hz = Some(df);
        }
        c.green_max_frequency_hz = Some(self.max_frequency_hz());
        c.time_step_s = Some(self.time_step_s());
        c
    }

    /// Whether the automatic settings take the finer grid of a tread with corners: a fresh flat
    /// (its chord meets the circle at a kink) at [`AUTO_CORNER_SPEED_M_S`] or more, with the
    /// corrected time quadrature.
    ///
    /// Why: where the tread has a corner, the contact force has a kink inside a time step, and the
    /// interpolation's correction (made for a smooth force: the mean error Δt²·P''/12 of a linear
    /// interpolation) is right only on average over where in the step the kink falls: the error
    /// left is J·Δt²·(u(1 − u)/2 − 1/12), J the force's change of slope and u the kink's place in
    /// the step. It is second order in Δt and changes sign from speed to speed. Measured on fresh
    /// flats of 40-100 mm (default vehicle and track) against Δt = 10 µs at 40 kHz: up to 0.22% at
    /// 40 µs and 10 kHz from 15 m/s on (0.034% at 10 m/s, 0.007% at 5 m/s), within 0.05% at 20 µs
    /// and 20 kHz at every speed from 5 to 40 m/s.
    fn fine_for_corners(&self) -> bool {
        self.time_quadrature == Quadrature::Corrected
            && self.flat_shape == FlatShape::Fresh
            && self.speed_m_s >= AUTO_CORNER_SPEED_M_S
    }

    /// Δt: the given value, or the automatic one ([`DEFAULT_TIME_STEP_S`], or
    /// [`AUTO_CORNER_TIME_STEP_S`] for a tread with corners at speed).
    pub fn time_step_s(&self) -> f64 {
        match self.time_step_s {
            Some(dt) => dt,
            None if self.fine_for_corners() => AUTO_CORNER_TIME_STEP_S,
            None => DEFAULT_TIME_STEP_S,
        }
    }

    /// f_max: the given value, or the automatic one ([`AUTO_MAX_FREQUENCY_HZ`] from
    /// [`AUTO_HIGH_SPEED_M_S`] on, with the corrected time quadrature on a continuous foundation;
    /// [`DEFAULT_MAX_FREQUENCY_HZ`] otherwise; a tread with corners takes [`AUTO_MAX_FREQUENCY_HZ`]
    /// from [`AUTO_CORNER_SPEED_M_S`] on, see [`Case::time_step_s`], on sleepers too where the
    /// bay is short enough for it).
    ///
    /// Why: with the corrected quadrature the error left at Δt = 40 µs is the frequency cut's, and
    /// it grows with the speed: on the paper's flat at 10 kHz +0.02% at 20 m/s, +0.03% at 30 m/s,
    /// +0.12% at 35 m/s, +0.17% at 40 m/s against 40 kHz; at 20 kHz +0.04% at 40 m/s. The exact
    /// taps need no Nyquist limit (each term is integrated, not sampled), so the frequency can rise
    /// without the time step falling. The sleepers' kernels keep 10 kHz: their tabulation's cost
    /// and the longest bay it allows ([`crate::track::discrete::max_spacing_m`]) depend on it.
    pub fn max_frequency_hz(&self) -> f64 {
        match self.green_max_frequency_hz {
            Some(f) => f,
            None if self.time_quadrature == Quadrature::Corrected
                && self.support == SupportModel::Continuous
                && (self.speed_m_s >= AUTO_HIGH_SPEED_M_S || self.fine_for_corners()) =>
            {
                AUTO_MAX_FREQUENCY_HZ
            }
            // On sleepers a tread with corners takes the higher band too, at its finer Δt (within
            // the Nyquist limit the sleepers' tabulation keeps), where the bay allows it.
            None if self.support == SupportModel::Discrete
                && self.fine_for_corners()
                && self.sleeper_spacing_m <= self.longest_bay_m(AUTO_MAX_FREQUENCY_HZ) =>
            {
                AUTO_MAX_FREQUENCY_HZ
            }
            None => DEFAULT_MAX_FREQUENCY_HZ,
        }
    }

    /// The longest sleeper bay the tabulation allows up to `max_frequency_hz`
    /// ([`crate::track::discrete::max_spacing_m`]).
    fn longest_bay_m(&self, max_frequency_hz: f64) -> f64 {
        let (e, i, m) = (self.rail_youngs_modulus_pa, self.rail_second_moment_m4, self.rail_mass_kg_m);
        crate::track::discrete::max_spacing_m(&self.rail(), e, i, m, max_frequency_hz)
    }

    /// Mb: the given value, or P0/g − Mw (for the bogie 2·P0/g − 2·Mw − Mf, its share on this
    /// bogie side).
    pub fn body_mass(&self) -> f64 {
        self.body_mass_kg.unwrap_or(match self.vehicle_model {
            VehicleModel::Bogie => {
                Bogie::default_body_mass_kg(self.static_load_n, self.wheel_mass_kg, self.bogie_mass_kg)
            }
            _ => self.static_load_n / GRAVITY_M_S2 - self.wheel_mass_kg,
        })
    }

    /// The bogie of a `"bogie"` case (its parameters, the body mass resolved), else `None`.
    pub fn bogie(&self) -> Option<Bogie> {
        (self.vehicle_model == VehicleModel::Bogie).then(|| Bogie {
            axle_spacing_m: self.axle_spacing_m,
            wheel_mass_kg: self.wheel_mass_kg,
            primary_stiffness_n_m: self.primary_stiffness_n_m,
            primary_damping_n_s_m: self.primary_damping_n_s_m,
            bogie_mass_kg: self.bogie_mass_kg,
            bogie_pitch_inertia_kg_m2: self.bogie_pitch_inertia_kg_m2,
            secondary_stiffness_n_m: self.secondary_stiffness_n_m,
            secondary_damping_n_s_m: self.secondary_damping_n_s_m,
            body_mass_kg: self.body_mass(),
        })
    }

    /// e: the given value, or the shape's default.
    pub fn flat_depth(&self) -> f64 {
        match (self.flat_depth_m, self.flat_shape) {
            (Some(e), _) => e,
            (None, FlatShape::Fresh) => Flat::fresh_depth(self.wheel_radius_m, self.flat_length_m),
            (None, _) => DEFAULT_ROUNDED_FLAT_DEPTH_M,
        }
    }

    /// The rail model with its section's data (the Timoshenko rail's G, κ and ρ).
    fn rail(&self) -> Rail {
        match self.rail_model {
            RailModel::Euler => Rail::Euler,
            RailModel::Timoshenko => Rail::Timoshenko(Timoshenko {
                rail_shear_modulus_pa: self.rail_shear_modulus_pa,
                rail_shear_coefficient: self.rail_shear_coefficient,
                rail_density_kg_m3: self.rail_density_kg_m3,
            }),
        }
    }

    /// The track the case describes (its values unchecked: [`Case::validate`] checks them).
    fn track(&self) -> Track {
        Track {
            rail_youngs_modulus_pa: self.rail_youngs_modulus_pa,
            rail_second_moment_m4: self.rail_second_moment_m4,
            rail_mass_kg_m: self.rail_mass_kg_m,
            pad_stiffness_n_m2: self.pad_stiffness_n_m2,
            pad_damping_n_s_m2: self.pad_damping_n_s_m2,
            sleeper_mass_kg_m: self.sleeper_mass_kg_m,
            ballast_stiffness_n_m2: self.ballast_stiffness_n_m2,
            ballast_damping_n_s_m2: self.ballast_damping_n_s_m2,
            rail: self.rail(),
            support: match self.support {
                SupportModel::Continuous => Support::Continuous,
                SupportModel::Discrete => Support::Discrete(Sleepers {
                    sleeper_spacing_m: self.sleeper_spacing_m,
                    sleeper_offset_m: self.sleeper_offset_m,
                }),
            },
        }
    }

    /// The Green's function's horizon T and frequency step df the run takes (s, Hz): each as given,
    /// or, left out (null), chosen from the track ([`crate::numerics::automatic_horizon`]: 0.06 s
    /// for the paper's track) and derived from T ([`crate::numerics::frequency_step_for`]: 10 Hz at
    /// 0.06 s). The track's parameters must be valid ([`Case::validate`] checks them first).
    ///
    /// Errors: no automatic horizon holds for the track (`green_horizon_s`), or the probe's own.
    pub fn green_settings(&self) -> Result<(f64, f64)> {
        let f_max = self.max_frequency_hz();
        let horizon = match self.green_horizon_s {
            Some(t) => t,
            None => crate::numerics::automatic_horizon(&self.track(), f_max)?.green_horizon_s,
        };
        let step = match self.green_frequency_step_hz {
            Some(df) => df,
            None => crate::numerics::frequency_step_for(horizon, f_max),
        };
        Ok((horizon, step))
    }

    /// Checks every parameter and splits the case into the physics and the numerical method.
    ///
    /// Errors name the field, the value and the allowed range; nothing is computed before all pass.
    pub fn resolve(&self) -> Result<(Problem, Method)> {
        self.validate()?;
        let c = self.filled();
        // The vehicle's and the flat's own constructors: their checks are a part of `validate`'s,
        // which has passed, so these cannot fail; they are the one way to either.
        let vehicle = Vehicle::new(
            c.vehicle_model,
            c.static_load_n,
            c.wheel_mass_kg,
            c.body_mass(),
            c.suspension_stiffness_n_m,
            c.suspension_damping_n_s_m,
        )?;
        let track = c.track();
        let outline = c.outline()?.map(Arc::new);
        let flat = match (&outline, c.flat_shape) {
            (Some(o), FlatShape::Profile) => {
                Flat::profile(c.flat_span_m(), o.max_drop_m(), c.wheel_radius_m, c.first_flat_time_s)
            }
            _ => Flat::new(c.flat_shape, c.flat_length_m, c.flat_depth(), c.wheel_radius_m, c.first_flat_time_s)?,
        };
        let excitation = Excitation { flat, outline, rail: Arc::new(c.rail_irregularity()?), contact_at_zero_m: 0.0 };
        let run = c.run_length();
        let bogie = c.bogie().map(|bogie| crate::problem::BogieSetup { bogie, flat_wheel: c.flat_wheel });
        let problem = Problem {
            vehicle,
            bogie,
            track,
            hertz_constant_n_m1_5: c.hertz_constant_n_m1_5,
            excitation,
            speed_m_s: c.speed_m_s,
            run,
        };
        let (green_horizon_s, green_frequency_step_hz) = self.green_settings()?;
        let method = Method {
            time_step_s: c.time_step_s(),
            green_horizon_s,
            green_max_frequency_hz: c.max_frequency_hz(),
            green_frequency_step_hz,
            time_quadrature: c.time_quadrature,
            solver: c.solver_method,
        };
        Ok((problem, method))
    }

    /// Checks every parameter against its allowed range (docs/model.md lists them).
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("speed_m_s", self.speed_m_s),
            ("static_load_n", self.static_load_n),
            ("wheel_mass_kg", self.wheel_mass_kg),
            ("suspension_stiffness_n_m", self.suspension_stiffness_n_m),
            ("wheel_radius_m", self.wheel_radius_m),
            ("rail_youngs_modulus_pa", self.rail_youngs_modulus_pa),
            ("rail_second_moment_m4", self.rail_second_moment_m4),
            ("rail_mass_kg_m", self.rail_mass_kg_m),
            ("pad_stiffness_n_m2", self.pad_stiffness_n_m2),
            ("sleeper_mass_kg_m", self.sleeper_mass_kg_m),
            ("ballast_stiffness_n_m2", self.ballast_stiffness_n_m2),
            ("hertz_constant_n_m1_5", self.hertz_constant_n_m1_5),
            ("flat_length_m", self.flat_length_m),
            ("duration_s", self.duration_s),
            ("time_step_s", self.time_step_s()),
            ("green_max_frequency_hz", self.max_frequency_hz()),
            ("rail_shear_modulus_pa", self.rail_shear_modulus_pa),
            ("rail_shear_coefficient", self.rail_shear_coefficient),
            ("rail_density_kg_m3", self.rail_density_kg_m3),
        ];
        for (field, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::invalid(field, x, "must be a finite number above 0"));
            }
        }
        let automatic =
            [("green_horizon_s", self.green_horizon_s), ("green_frequency_step_hz", self.green_frequency_step_hz)];
        for (field, x) in automatic {
            if let Some(x) = x {
                if !(x.is_finite() && x > 0.0) {
                    return Err(Error::invalid(
                        field,
                        x,
                        "must be a finite number above 0, or null for the automatic choice",
                    ));
                }
            }
        }
        let non_negative = [
            ("suspension_damping_n_s_m", self.suspension_damping_n_s_m),
            ("pad_damping_n_s_m2", self.pad_damping_n_s_m2),
            ("ballast_damping_n_s_m2", self.ballast_damping_n_s_m2),
            ("first_flat_time_s", self.first_flat_time_s),
        ];
        for (field, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::invalid(field, x, "must be a finite number, 0 or above"));
            }
        }
        if self.pad_damping_n_s_m2 + self.ballast_damping_n_s_m2 <= 0.0 {
            return Err(Error::invalid(
                "pad_damping_n_s_m2",
                self.pad_damping_n_s_m2,
                "pad and ballast damping cannot both be 0: the track Green's function would never decay",
            ));
        }
        if self.speed_m_s > 150.0 {
            return Err(Error::invalid("speed_m_s", self.speed_m_s, "must be in (0, 150] m/s"));
        }
        if let Some(mb) = self.body_mass_kg {
            if !(mb.is_finite() && mb > 0.0) {
                return Err(Error::invalid(
                    "body_mass_kg",
                    mb,
                    "must be a finite number above 0, or null for P0/g − Mw",
                ));
            }
        } else if self.vehicle_model == VehicleModel::Vehicle && self.body_mass() <= 0.0 {
            return Err(Error::invalid(
                "static_load_n",
                self.static_load_n,
                format!(
                    "the default body mass P0/g − Mw = {} kg is not positive; raise the load above {} N or set body_mass_kg",
                    self.body_mass().shown(),
                    (self.wheel_mass_kg * GRAVITY_M_S2).shown()
                ),
            ));
        } else if self.vehicle_model == VehicleModel::Bogie && self.body_mass() <= 0.0 {
            return Err(Error::invalid(
                "static_load_n",
                self.static_load_n,
                format!(
                    "the bogie's default body mass 2·P0/g − 2·Mw − Mf = {} kg is not positive; raise the load above {} N or set body_mass_kg",
                    self.body_mass().shown(),
                    ((2.0 * self.wheel_mass_kg + self.bogie_mass_kg) * GRAVITY_M_S2 / 2.0).shown()
                ),
            ));
        }
        self.validate_bogie()?;
        self.validate_flat()?;
        self.validate_irregularities()?;
        self.validate_support()?;
        let (horizon, step) = self.green_settings()?;
        self.validate_numerics(horizon, step)
    }

    /// The bogie's parameters (checked whatever the vehicle model, so that a swept value fails
    /// the same way on every model): the spacing in (0, 100] m, masses, inertia and stiffnesses
    /// finite and above 0, dampings 0 or above.
    fn validate_bogie(&self) -> Result<()> {
        let positive = [
            ("primary_stiffness_n_m", self.primary_stiffness_n_m),
            ("bogie_mass_kg", self.bogie_mass_kg),
            ("bogie_pitch_inertia_kg_m2", self.bogie_pitch_inertia_kg_m2),
            ("secondary_stiffness_n_m", self.secondary_stiffness_n_m),
        ];
        for (field, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::invalid(field, x, "must be a finite number above 0"));
            }
        }
        for (field, x) in [
            ("primary_damping_n_s_m", self.primary_damping_n_s_m),
            ("secondary_damping_n_s_m", self.secondary_damping_n_s_m),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::invalid(field, x, "must be a finite number, 0 or above"));
            }
        }
        if !(self.axle_spacing_m.is_finite() && self.axle_spacing_m > 0.0 && self.axle_spacing_m <= 100.0) {
            return Err(Error::invalid("axle_spacing_m", self.axle_spacing_m, "must be in (0, 100] m"));
        }
        Ok(())
    }

    /// The sleepers: spacing finite and above 0 and long enough for the discrete method's
    /// resolution, offset in [0, spacing). Checked whatever the support, so that a swept spacing
    /// fails the same way on either.
    fn validate_support(&self) -> Result<()> {
        let d = self.sleeper_spacing_m;
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::invalid("sleeper_spacing_m", d, "must be a finite number above 0"));
        }
        let offset = self.sleeper_offset_m;
        if !(offset.is_finite() && offset >= 0.0 && offset < d) {
            return Err(Error::invalid(
                "sleeper_offset_m",
                offset,
                format!("must be in [0, sleeper_spacing_m) = [0, {}) m", d.shown()),
            ));
        }
        if self.support == SupportModel::Discrete {
            let shortest = crate::solver::track_discrete::min_spacing_m(self.speed_m_s, self.time_step_s());
            if d < shortest {
                return Err(Error::invalid(
                    "sleeper_spacing_m",
                    d,
                    format!(
                        "must be at least {} m at this speed and time step: the contact must take at least {} \
                         time steps to cross a bay (V·Δt = {} m), to resolve the sleeper passing",
                        shortest.shown(),
                        crate::solver::track_discrete::MIN_STEPS_PER_BAY,
                        (self.speed_m_s * self.time_step_s()).shown()
                    ),
                ));
            }
            // Past this spacing the Floquet solve over a bay loses its digits (track::discrete).
            let f_max = self.max_frequency_hz();
            let longest = self.longest_bay_m(f_max);
            if d > longest {
                return Err(crate::track::discrete::spacing_error(&self.rail(), d, shortest, longest, f_max));
            }
        }
        Ok(())
    }

    fn validate_flat(&self) -> Result<()> {
        let r = self.wheel_radius_m;
        let circumference = 2.0 * std::f64::consts::PI * r;
        if self.flat_length_m >= circumference {
            return Err(Error::invalid(
                "flat_length_m",
                self.flat_length_m,
                format!("must be below the wheel circumference 2πR = {} m", shown_fixed(circumference, 6)),
            ));
        }
        if self.flat_shape == FlatShape::Fresh && self.flat_length_m >= 2.0 * r {
            return Err(Error::invalid(
                "flat_length_m",
                self.flat_length_m,
                format!(
                    "a fresh flat is a chord: its length must be below the wheel diameter 2R = {} m",
                    (2.0 * r).shown()
                ),
            ));
        }
        if let Some(e) = self.flat_depth_m {
            if !(e.is_finite() && e > 0.0 && e < r) {
                return Err(Error::invalid(
                    "flat_depth_m",
                    e,
                    format!("must be above 0 and below the wheel radius {} m", r.shown()),
                ));
            }
            if self.flat_shape == FlatShape::Fresh {
                let expected = Flat::fresh_depth(r, self.flat_length_m);
                if (e - expected).abs() > 0.01 * expected {
                    return Err(Error::invalid(
                        "flat_depth_m",
                        e,
                        format!(
                            "a fresh flat's depth follows from its length: R − sqrt(R² − l²) = {expected:.6e} m (within 1%); leave it out"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The numerical settings' checks, with the horizon and frequency step the run takes.
    fn validate_numerics(&self, horizon_s: f64, df: f64) -> Result<()> {
        let dt = self.time_step_s();
        let f_max = self.max_frequency_hz();
        if dt >= horizon_s {
            return Err(Error::invalid(
                "time_step_s",
                dt,
                format!("must be below green_horizon_s = {} s", horizon_s.shown()),
            ));
        }
        if df >= f_max {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!("must be below green_max_frequency_hz = {} Hz", f_max.shown()),
            ));
        }
        // An explicit step too coarse for the automatic horizon: the step is the one given.
        if self.green_horizon_s.is_none() && self.green_frequency_step_hz.is_some() && horizon_s * df >= 1.0 {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!(
                    "must be below 1/green_horizon_s = {} Hz: the horizon chosen for this track is {} s (leave the step \
                     out to have it derived, {} Hz)",
                    (1.0 / horizon_s).shown(),
                    horizon_s.shown(),
                    crate::numerics::frequency_step_for(horizon_s, f_max).shown()
                ),
            ));
        }
        if f_max / df > 1.0e6 {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!("gives {} frequencies; at most 1e6 are allowed (raise the step)", shown_fixed(f_max / df, 0)),
            ));
        }
        // The discrete inverse transform is periodic with period 1/df: the horizon must fit in it.
        if horizon_s >= 1.0 / df {
            return Err(Error::invalid(
                "green_horizon_s",
                horizon_s,
                format!(
                    "must be below 1/green_frequency_step_hz = {} s, the period of the discrete inverse transform",
                    (1.0 / df).shown()
                ),
            ));
        }
        // Δt must resolve the highest frequency of the Green's function (Nyquist) when the kernels
        // are sampled (the product rule; on sleepers, whose kernels keep it); the corrected
        // quadrature integrates each term exactly, at any frequency.
        let sampled = self.time_quadrature == Quadrature::Product || self.support == SupportModel::Discrete;
        if sampled && dt > 0.5 / f_max * (1.0 + 1e-12) {
            return Err(Error::invalid(
                "time_step_s",
                dt,
                format!(
                    "must be at most 1/(2·green_max_frequency_hz) = {:e} s to resolve the Green's function",
                    0.5 / f_max
                ),
            ));
        }
        // The summary's windows start at the first passage: the run must see the flat cross once.
        let first_crossing = self.first_flat_time_s + self.flat_span_m() / self.speed_m_s;
        if self.flat_passages.is_none() && first_crossing > self.duration_s {
            return Err(Error::invalid(
                "duration_s",
                self.duration_s,
                format!(
                    "must be at least first_flat_time_s + flat_length_m/speed_m_s = {} s, so that the flat crosses the contact once",
                    first_crossing.shown()
                ),
            ));
        }
        if (f_max / df - (f_max / df).round()).abs() > 1e-9 * (f_max / df) {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!("must divide green_max_frequency_hz = {} Hz a whole number of times", f_max.shown()),
            ));
        }
        let end = self.end_time_s();
        if end / dt > MAX_STEPS {
            return Err(Error::invalid(
                "time_step_s",
                dt,
                format!(
                    "the run of {} s would take {:.3e} steps; at most {MAX_STEPS:e} are allowed",
                    end.shown(),
                    end / dt
                ),
            ));
        }
        // The moving Green's function costs (frequencies) × (lags) complex products.
        let work = (f_max / df + 1.0) * (horizon_s / dt + 1.0);
        if work > MAX_GREEN_WORK {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!(
                    "with green_horizon_s / time_step_s = {} lags, {} frequencies need {work:.2e} products per speed; at most {MAX_GREEN_WORK:e} are allowed (100 times the default): raise the frequency step or the time step",
                    shown_fixed(horizon_s / dt, 0),
                    shown_fixed(f_max / df, 0)
                ),
            ));
        }
        if !matches!(self.flat_shape, FlatShape::None | FlatShape::Profile) {
            let per_step = self.speed_m_s * dt;
            if per_step > self.flat_length_m / 10.0 {
                return Err(Error::invalid(
                    "time_step_s",
                    dt,
                    format!(
                        "the wheel rolls {per_step:.3e} m a step, more than a tenth of the flat ({} m): lower it below {:.3e} s",
                        self.flat_length_m.shown(),
                        self.flat_length_m / 10.0 / self.speed_m_s
                    ),
                ));
            }
        }
        Ok(())
    }

    /// When the run ends (s): `duration_s`, or the end of the last asked passage plus a margin.
    pub fn end_time_s(&self) -> f64 {
        let rev = 2.0 * std::f64::consts::PI * self.wheel_radius_m / self.speed_m_s;
        self.run_length().end_time_s(self.first_flat_time_s, rev, self.flat_span_m() / self.speed_m_s)
    }

    /// The length of tread a passage waits for (m): `flat_length_m`, or for a profile R·Δθ over
    /// the smallest arc that holds every non-zero Δr of its table (2πR with a polygon on it).
    pub fn flat_span_m(&self) -> f64 {
        match (self.flat_shape, self.wheel_profile_file.table()) {
            (FlatShape::Profile, Some(t)) => {
                let polygon = self.wheel_polygon_order > 0 && self.wheel_polygon_amplitude_m != 0.0;
                let extent = if polygon { 2.0 * std::f64::consts::PI } else { defect_extent_rad(t) };
                self.wheel_radius_m * extent
            }
            _ => self.flat_length_m,
        }
    }

    /// A number of flat passages when `flat_passages` is set, else `duration_s`.
    pub fn run_length(&self) -> RunLength {
        match self.flat_passages {
            Some(n) => RunLength::Passages(n),
            None => RunLength::Duration(self.duration_s),
        }
    }
}

/// The smallest arc (rad) that holds every non-zero Δr of a wheel profile table (periodic,
/// linear between points): 2π less the longest run of segments that are zero at both ends.
fn defect_extent_rad(t: &Table) -> f64 {
    let n = t.len();
    let two_pi = 2.0 * std::f64::consts::PI;
    let width = |i: usize| if i + 1 < n { t.x[i + 1] - t.x[i] } else { t.x[0] + two_pi - t.x[i] };
    let zero = |i: usize| t.y[i] == 0.0 && t.y[(i + 1) % n] == 0.0;
    if (0..n).all(zero) {
        return 0.0;
    }
    // Walk twice round, so that a zero run across the table's end is whole.
    let (mut longest, mut current) = (0.0_f64, 0.0);
    for k in 0..2 * n {
        let i = k % n;
        if zero(i) {
            current += width(i);
            longest = longest.max(current);
        } else {
            current = 0.0;
        }
    }
    two_pi - longest.min(two_pi)
}

/// Names of the parameters that name files, with their CSV headers.
const FILE_HEADERS: [(&str, [&str; 2]); 3] = [
    ("wheel_profile_file", ["angle_rad", "radius_deviation_m"]),
    ("rail_profile_file", ["x_m", "rail_height_m"]),
    ("rail_roughness", ["wavelength_m", "level_db"]),
];

/// The largest |Δr| of a wheel outline, as a fraction of R: beyond it the tread is no longer a
/// wheel's (and the rolling geometry's star-shaped outline would not hold).
pub const MAX_TREAD_DEVIATION_OF_RADIUS: f64 = 0.05;

impl Case {
    /// The file parameters this case sets, with their paths as given: (parameter, path). A program
    /// that runs the case reads each file (relative to the case or study file) and hands its text
    /// to [`Case::load_file`]; the core reads no files.
    pub fn files(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        if let Some(p) = &self.wheel_profile_file.path {
            out.push(("wheel_profile_file", p.clone()));
        }
        if let Some(p) = &self.rail_profile_file.path {
            out.push(("rail_profile_file", p.clone()));
        }
        if let RoughnessChoice::File(FileParam { path: Some(p), .. }) = &self.rail_roughness {
            out.push(("rail_roughness", p.clone()));
        }
        out
    }

    /// Loads the table of the file that `parameter` names from the file's text: parsed and checked
    /// here (header, numbers, order, periodicity, known bands), every error naming the file and
    /// the line.
    pub fn load_file(&mut self, parameter: &str, text: &str) -> Result<()> {
        let header = FILE_HEADERS
            .iter()
            .find(|(n, _)| *n == parameter)
            .map(|(_, h)| *h)
            .ok_or_else(|| Error::invalid(parameter, "(a file)", "is not a parameter that names a file"))?;
        let slot = match parameter {
            "wheel_profile_file" => &mut self.wheel_profile_file,
            "rail_profile_file" => &mut self.rail_profile_file,
            _ => match &mut self.rail_roughness {
                RoughnessChoice::File(f) => f,
                other => {
                    return Err(Error::invalid(parameter, other.to_json(), "names no file: there is nothing to load"))
                }
            },
        };
        let file = slot.path.clone().ok_or_else(|| Error::invalid(parameter, Value::Null, "names no file"))?;
        let mut t = table::parse(parameter, &file, text, header)?;
        match parameter {
            "wheel_profile_file" => check_wheel_profile(parameter, &mut t)?,
            "rail_profile_file" => {
                table::increasing(parameter, &t, "positions")?;
                if let Some(i) = (0..t.len()).find(|&i| !(t.y[i].abs() <= 0.05)) {
                    return Err(t.error(parameter, Some(i), format!("rail height {} m: beyond ±0.05 m", t.y[i])));
                }
            }
            _ => {
                Spectrum::from_table(parameter, &t)?;
            }
        }
        slot.table = Some(Arc::new(t));
        Ok(())
    }

    /// The table loaded for the file parameter `parameter`, if any: shared, so that a program
    /// running many cases of one file (a study) parses it once and hands it to each case with
    /// [`Case::put_table`].
    pub fn loaded_table(&self, parameter: &str) -> Option<Arc<Table>> {
        match parameter {
            "wheel_profile_file" => self.wheel_profile_file.table.clone(),
            "rail_profile_file" => self.rail_profile_file.table.clone(),
            "rail_roughness" => match &self.rail_roughness {
                RoughnessChoice::File(f) => f.table.clone(),
                _ => None,
            },
            _ => None,
        }
    }

    /// Gives the file parameter `parameter` a table already loaded (by [`Case::load_file`] into
    /// another case, see [`Case::loaded_table`]). The table must be of the file this case names:
    /// another file's is refused, naming both.
    pub fn put_table(&mut self, parameter: &str, table: Arc<Table>) -> Result<()> {
        let slot = match parameter {
            "wheel_profile_file" => &mut self.wheel_profile_file,
            "rail_profile_file" => &mut self.rail_profile_file,
            "rail_roughness" => match &mut self.rail_roughness {
                RoughnessChoice::File(f) => f,
                other => {
                    return Err(Error::invalid(parameter, other.to_json(), "names no file: there is nothing to load"))
                }
            },
            _ => return Err(Error::invalid(parameter, "(a file)", "is not a parameter that names a file")),
        };
        match &slot.path {
            Some(p) if *p == table.file() => {
                slot.table = Some(table);
                Ok(())
            }
            named => Err(Error::invalid(
                parameter,
                named.as_deref().map_or(Value::Null, Value::from),
                format!("was given the table of another file, `{}`", table.file()),
            )),
        }
    }

    /// The irregularity parameters: each in range, files named where a shape needs them and
    /// loaded, the dip within the run.
    fn validate_irregularities(&self) -> Result<()> {
        let r = self.wheel_radius_m;
        let profile = self.flat_shape == FlatShape::Profile;
        match (profile, &self.wheel_profile_file.path) {
            (true, None) => {
                return Err(Error::invalid(
                    "flat_shape",
                    "profile",
                    "needs wheel_profile_file: the CSV of the tread's radius deviation",
                ))
            }
            (false, Some(p)) => {
                return Err(Error::invalid(
                    "wheel_profile_file",
                    p.as_str(),
                    format!("is read only with flat_shape = \"profile\" (here \"{}\")", self.flat_shape.name()),
                ))
            }
            _ => {}
        }
        let turn = 2.0 * std::f64::consts::PI;
        if !(self.wheel_profile_start_rad >= 0.0 && self.wheel_profile_start_rad < turn) {
            return Err(Error::invalid(
                "wheel_profile_start_rad",
                self.wheel_profile_start_rad,
                "must be in [0, 2π) rad, the profile's angles",
            ));
        }
        let max_dev = MAX_TREAD_DEVIATION_OF_RADIUS * r;
        let a = self.wheel_polygon_amplitude_m;
        if !(a.is_finite() && a.abs() <= max_dev) {
            return Err(Error::invalid(
                "wheel_polygon_amplitude_m",
                a,
                format!(
                    "must be finite and at most {} of the wheel radius: |A| ≤ {} m",
                    MAX_TREAD_DEVIATION_OF_RADIUS,
                    max_dev.shown()
                ),
            ));
        }
        if a != 0.0 && self.wheel_polygon_order == 0 {
            return Err(Error::invalid(
                "wheel_polygon_order",
                0.0,
                "must be 1 or more with a wheel_polygon_amplitude_m (0 is no polygon)",
            ));
        }
        if let Some(t) = self.wheel_profile_file.loaded("wheel_profile_file")? {
            if let Some(i) = (0..t.len()).rev().max_by(|&i, &j| t.y[i].abs().total_cmp(&t.y[j].abs())) {
                if t.y[i].abs() + a.abs() > max_dev {
                    return Err(t.error(
                        "wheel_profile_file",
                        Some(i),
                        format!(
                            "deviation too large: |Δr| = {} m (with the polygon's {} m) is more than {} of the wheel radius {} m",
                            t.y[i].abs(),
                            a.abs(),
                            MAX_TREAD_DEVIATION_OF_RADIUS,
                            r.shown()
                        ),
                    ));
                }
            }
        }
        self.rail_profile_file.loaded("rail_profile_file")?;
        let (l, e, x0) = (self.rail_dip_length_m, self.rail_dip_depth_m, self.rail_dip_position_m);
        if !(l.is_finite() && l >= 0.0) {
            return Err(Error::invalid("rail_dip_length_m", l, "must be a finite number, 0 (none) or above"));
        }
        if !(e.is_finite() && e.abs() <= 0.05) {
            return Err(Error::invalid("rail_dip_depth_m", e, "must be finite, within ±0.05 m (0 is none)"));
        }
        if !(x0.is_finite() && x0 >= 0.0) {
            return Err(Error::invalid("rail_dip_position_m", x0, "must be a finite number, 0 or above"));
        }
        if l == 0.0 && e != 0.0 {
            return Err(Error::invalid(
                "rail_dip_length_m",
                l,
                "must be above 0 for a dip of non-zero rail_dip_depth_m",
            ));
        }
        if l > 0.0 && e != 0.0 {
            let rolled = self.speed_m_s * self.end_time_s();
            if l > rolled {
                return Err(Error::invalid(
                    "rail_dip_length_m",
                    l,
                    format!("the dip is longer than the run: the wheel rolls {} m in it", shown_fixed(rolled, 4)),
                ));
            }
            if x0 >= rolled {
                return Err(Error::invalid(
                    "rail_dip_position_m",
                    x0,
                    format!("the wheel never reaches the dip: it rolls {} m in the run", shown_fixed(rolled, 4)),
                ));
            }
        }
        let offset = self.rail_roughness_offset_db;
        if !(offset.is_finite() && offset.abs() <= 60.0) {
            return Err(Error::invalid("rail_roughness_offset_db", offset, "must be finite, within ±60 dB"));
        }
        if let RoughnessChoice::File(f) = &self.rail_roughness {
            f.loaded("rail_roughness")?;
        }
        Ok(())
    }

    /// The tread's out-of-round outline: the profile, the polygon, both, or none.
    fn outline(&self) -> Result<Option<Outline>> {
        let table = self.wheel_profile_file.loaded("wheel_profile_file")?;
        let polygon = self.wheel_polygon_order > 0 && self.wheel_polygon_amplitude_m != 0.0;
        if table.is_none() && !polygon {
            return Ok(None);
        }
        let (angles, values) = table.map_or((&[][..], &[][..]), |t| (&t.x[..], &t.y[..]));
        let deviation = Deviation {
            angles,
            values,
            order: if polygon { self.wheel_polygon_order } else { 0 },
            amplitude_m: if polygon { self.wheel_polygon_amplitude_m } else { 0.0 },
        };
        Ok(Some(Outline::new(self.wheel_radius_m, &deviation, self.wheel_profile_start_rad)))
    }

    /// The rail's irregularity: profile, dip and roughness (band-limited for this run).
    fn rail_irregularity(&self) -> Result<RailIrregularity> {
        let profile = self.rail_profile_file.loaded("rail_profile_file")?.map(|t| Arc::new(t.clone()));
        let dip = (self.rail_dip_length_m > 0.0 && self.rail_dip_depth_m != 0.0).then_some(Dip {
            length_m: self.rail_dip_length_m,
            depth_m: self.rail_dip_depth_m,
            position_m: self.rail_dip_position_m,
        });
        let spectrum = match &self.rail_roughness {
            RoughnessChoice::None => None,
            RoughnessChoice::Iso3095 => Some(Spectrum::iso3095()),
            RoughnessChoice::File(f) => {
                let t = f.loaded("rail_roughness")?.expect("a file roughness names a file");
                Some(Spectrum::from_table("rail_roughness", t)?)
            }
        };
        let roughness = match spectrum {
            None => None,
            Some(spectrum) => {
                let spec = RoughnessSpec {
                    spectrum,
                    offset_db: self.rail_roughness_offset_db,
                    cnossos_filter: self.contact_filter == ContactFilter::Cnossos,
                    seed: self.roughness_seed,
                };
                Some(Roughness::new(&spec, self.shortest_roughness_wavelength_m())?)
            }
        };
        Ok(RailIrregularity { profile, dip, roughness })
    }

    /// The shortest roughness wavelength a run resolves (m): V / min(f_max, 1/(2Δt)). Shorter
    /// wavelengths pass the contact above the Green's function's frequency cut or above the time
    /// step's Nyquist frequency; they are left out rather than aliased.
    pub fn shortest_roughness_wavelength_m(&self) -> f64 {
        self.speed_m_s / self.max_frequency_hz().min(0.5 / self.time_step_s())
    }
}

/// A wheel profile's angles: in [0, 2π), strictly increasing; a last row at 2π repeats the first
/// (it is dropped when it does, refused when it does not: the table is periodic).
fn check_wheel_profile(parameter: &str, t: &mut Table) -> Result<()> {
    let two_pi = 2.0 * std::f64::consts::PI;
    table::increasing(parameter, t, "angles")?;
    if t.x[0] < 0.0 {
        return Err(t.error(parameter, Some(0), format!("angle {} rad is below 0: the table covers [0, 2π)", t.x[0])));
    }
    let last = t.len() - 1;
    if (t.x[last] - two_pi).abs() <= 1e-9 && last > 0 {
        if t.x[0] != 0.0 || t.y[last] != t.y[0] {
            return Err(t.error(
                parameter,
                Some(last),
                format!(
                    "not periodic: the row at 2π has Δr = {} m, but the table starts with Δr = {} m at {} rad",
                    t.y[last], t.y[0], t.x[0]
                ),
            ));
        }
        t.x.pop();
        t.y.pop();
        t.lines.pop();
    } else if t.x[last] >= two_pi {
        return Err(t.error(
            parameter,
            Some(last),
            format!("angle {} rad is 2π or beyond: the table covers [0, 2π) and repeats itself", t.x[last]),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod parameter_table {
    use super::*;

    /// The table is the struct's declaration: every name in order, each unit the one its name's
    /// suffix spells, the kinds and choices of the values the parser takes, every doc comment.
    #[test]
    fn the_parameter_table_is_the_declaration() {
        let names: Vec<&str> = Case::PARAMETERS.iter().map(|p| p.name).collect();
        assert_eq!(names, Case::NAMES);
        let by = |n: &str| Case::PARAMETERS.iter().find(|p| p.name == n).unwrap();
        assert_eq!((by("speed_m_s").unit, by("speed_m_s").default_json()), ("m/s", serde_json::json!(15.0)));
        assert_eq!(by("pad_stiffness_n_m2").unit, "N/m²");
        assert_eq!(by("body_mass_kg").default_json(), Value::Null);
        assert_eq!(by("flat_passages").kind, ParameterKind::Integer);
        assert_eq!(
            (by("support").kind, by("support").choices),
            (ParameterKind::Choice, &["continuous", "discrete"][..])
        );
        assert!(by("time_step_s").meaning().starts_with("Δt (s); null (the default) means automatic: 40 µs"));
        assert_eq!(
            by("sleeper_offset_m").meaning(),
            "The position of sleeper 0, in [0, spacing): the sleepers are at offset + j·d, the wheel at x = 0 at t = 0 (m; discrete support)."
        );
        for p in Case::PARAMETERS {
            assert!(!p.meaning().is_empty(), "{}", p.name);
            assert_eq!(p.kind == ParameterKind::Choice, !p.choices.is_empty(), "{}", p.name);
            if let (Value::String(s), ParameterKind::Choice) = (p.default_json(), p.kind) {
                assert!(p.choices.contains(&s.as_str()), "{}", p.name);
            }
        }
        // Without a unit: the choices, a count and a ratio.
        let unitless: Vec<&str> = Case::PARAMETERS.iter().filter(|p| p.unit.is_empty()).map(|p| p.name).collect();
        let expected = [
            "vehicle_model",
            "flat_shape",
            "flat_passages",
            "time_quadrature",
            "solver_method",
            "rail_model",
            "rail_shear_coefficient",
            "support",
            "flat_wheel",
            "wheel_profile_file",
            "wheel_polygon_order",
            "rail_profile_file",
            "rail_roughness",
            "roughness_seed",
            "contact_filter",
        ];
        assert_eq!(unitless, expected);
    }
}
