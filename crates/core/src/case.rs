//! The case: one flat set of named parameters, as in docs/model.md.
//!
//! This file is the single source of truth for every parameter's name, type, default (the paper's
//! numerical application) and allowed range. Case files, study files, Parquet columns and the
//! summary's echo all use these names. A [`Case`] is split into the physics ([`Problem`]) and the
//! numerical settings ([`Method`]) by [`Case::resolve`].

use crate::error::{shown_fixed, Error, Result, Shown};
use crate::flat::{Flat, FlatShape};
use crate::problem::{Method, Problem, RunLength, SolverMethod};
use crate::track::{Quadrature, Rail, RailModel, Sleepers, Support, SupportModel, Timoshenko, Track};
use crate::vehicle::{Vehicle, VehicleModel};
use serde_json::{Map, Value};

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
}

impl ParameterKind {
    /// `number`, `integer` or `choice`.
    pub fn as_str(self) -> &'static str {
        match self {
            ParameterKind::Number => "number",
            ParameterKind::Integer => "integer",
            ParameterKind::Choice => "choice",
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
    /// `"vehicle"` (body, suspension and wheel) or `"wheel_only"`.
    vehicle_model: VehicleModel = VehicleModel::Vehicle => "",
    /// P0, the static wheel load (N).
    static_load_n: f64 = 100_000.0 => "N",
    /// Mw, the wheel mass (kg).
    wheel_mass_kg: f64 = 750.0 => "kg",
    /// Mb, the body mass carried by the wheel (kg); `None` means P0/g − Mw.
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
    /// `"rounded"`, `"fresh"` or `"none"`.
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
    /// Δt (s).
    time_step_s: f64 = 4.0e-5 => "s",
    /// T, the track Green's function horizon (s).
    green_horizon_s: f64 = 0.06 => "s",
    /// Upper limit of the inverse Fourier integral (Hz); `None` means automatic: 20 kHz from
    /// 30 m/s on with the `"corrected"` time quadrature on a continuous foundation, 10 kHz
    /// otherwise (see docs/numerics.md).
    green_max_frequency_hz: Option<f64> = None => "Hz",
    /// Frequency step of the inverse Fourier integral (Hz).
    green_frequency_step_hz: f64 = 10.0 => "Hz",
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
}

/// The automatic `green_max_frequency_hz` below [`AUTO_HIGH_SPEED_M_S`] (Hz): the paper's.
pub const DEFAULT_MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// The automatic `green_max_frequency_hz` from [`AUTO_HIGH_SPEED_M_S`] on (Hz): see
/// [`Case::max_frequency_hz`].
pub const AUTO_MAX_FREQUENCY_HZ: f64 = 20_000.0;

/// The speed from which the automatic `green_max_frequency_hz` is [`AUTO_MAX_FREQUENCY_HZ`] (m/s).
pub const AUTO_HIGH_SPEED_M_S: f64 = 30.0;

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
        c.body_mass_kg = if mb > 0.0 || self.vehicle_model == VehicleModel::Vehicle { Some(mb) } else { None };
        c.flat_depth_m = Some(self.flat_depth());
        c.green_max_frequency_hz = Some(self.max_frequency_hz());
        c
    }

    /// f_max: the given value, or the automatic one ([`AUTO_MAX_FREQUENCY_HZ`] from
    /// [`AUTO_HIGH_SPEED_M_S`] on, with the corrected time quadrature on a continuous foundation;
    /// [`DEFAULT_MAX_FREQUENCY_HZ`] otherwise).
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
                && self.speed_m_s >= AUTO_HIGH_SPEED_M_S =>
            {
                AUTO_MAX_FREQUENCY_HZ
            }
            None => DEFAULT_MAX_FREQUENCY_HZ,
        }
    }

    /// Mb: the given value, or P0/g − Mw.
    pub fn body_mass(&self) -> f64 {
        self.body_mass_kg.unwrap_or(self.static_load_n / GRAVITY_M_S2 - self.wheel_mass_kg)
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
        let track = Track {
            rail_youngs_modulus_pa: c.rail_youngs_modulus_pa,
            rail_second_moment_m4: c.rail_second_moment_m4,
            rail_mass_kg_m: c.rail_mass_kg_m,
            pad_stiffness_n_m2: c.pad_stiffness_n_m2,
            pad_damping_n_s_m2: c.pad_damping_n_s_m2,
            sleeper_mass_kg_m: c.sleeper_mass_kg_m,
            ballast_stiffness_n_m2: c.ballast_stiffness_n_m2,
            ballast_damping_n_s_m2: c.ballast_damping_n_s_m2,
            rail: c.rail(),
            support: match c.support {
                SupportModel::Continuous => Support::Continuous,
                SupportModel::Discrete => Support::Discrete(Sleepers {
                    sleeper_spacing_m: c.sleeper_spacing_m,
                    sleeper_offset_m: c.sleeper_offset_m,
                }),
            },
        };
        let flat = Flat::new(c.flat_shape, c.flat_length_m, c.flat_depth(), c.wheel_radius_m, c.first_flat_time_s)?;
        let run = c.run_length();
        let problem = Problem {
            vehicle,
            track,
            hertz_constant_n_m1_5: c.hertz_constant_n_m1_5,
            flat,
            speed_m_s: c.speed_m_s,
            run,
        };
        let method = Method {
            time_step_s: c.time_step_s,
            green_horizon_s: c.green_horizon_s,
            green_max_frequency_hz: c.max_frequency_hz(),
            green_frequency_step_hz: c.green_frequency_step_hz,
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
            ("time_step_s", self.time_step_s),
            ("green_horizon_s", self.green_horizon_s),
            ("green_max_frequency_hz", self.max_frequency_hz()),
            ("green_frequency_step_hz", self.green_frequency_step_hz),
            ("rail_shear_modulus_pa", self.rail_shear_modulus_pa),
            ("rail_shear_coefficient", self.rail_shear_coefficient),
            ("rail_density_kg_m3", self.rail_density_kg_m3),
        ];
        for (field, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::invalid(field, x, "must be a finite number above 0"));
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
        }
        self.validate_flat()?;
        self.validate_support()?;
        self.validate_numerics()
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
            let shortest = crate::solver::track_discrete::min_spacing_m(self.speed_m_s, self.time_step_s);
            if d < shortest {
                return Err(Error::invalid(
                    "sleeper_spacing_m",
                    d,
                    format!(
                        "must be at least {} m at this speed and time step: the contact must take at least {} \
                         time steps to cross a bay (V·Δt = {} m), to resolve the sleeper passing",
                        shortest.shown(),
                        crate::solver::track_discrete::MIN_STEPS_PER_BAY,
                        (self.speed_m_s * self.time_step_s).shown()
                    ),
                ));
            }
            // Past this spacing the Floquet solve over a bay loses its digits (track::discrete).
            let rail = self.rail();
            let (e, i, m, f_max) =
                (self.rail_youngs_modulus_pa, self.rail_second_moment_m4, self.rail_mass_kg_m, self.max_frequency_hz());
            let longest = crate::track::discrete::max_spacing_m(&rail, e, i, m, f_max);
            if d > longest {
                return Err(crate::track::discrete::spacing_error(&rail, d, shortest, longest, f_max));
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

    fn validate_numerics(&self) -> Result<()> {
        let dt = self.time_step_s;
        let f_max = self.max_frequency_hz();
        let df = self.green_frequency_step_hz;
        if dt >= self.green_horizon_s {
            return Err(Error::invalid(
                "time_step_s",
                dt,
                format!("must be below green_horizon_s = {} s", self.green_horizon_s.shown()),
            ));
        }
        if df >= f_max {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!("must be below green_max_frequency_hz = {} Hz", f_max.shown()),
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
        if self.green_horizon_s >= 1.0 / df {
            return Err(Error::invalid(
                "green_horizon_s",
                self.green_horizon_s,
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
        let first_crossing = self.first_flat_time_s + self.flat_length_m / self.speed_m_s;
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
        let work = (f_max / df + 1.0) * (self.green_horizon_s / dt + 1.0);
        if work > MAX_GREEN_WORK {
            return Err(Error::invalid(
                "green_frequency_step_hz",
                df,
                format!(
                    "with green_horizon_s / time_step_s = {} lags, {} frequencies need {work:.2e} products per speed; at most {MAX_GREEN_WORK:e} are allowed (100 times the default): raise the frequency step or the time step",
                    shown_fixed(self.green_horizon_s / dt, 0),
                    shown_fixed(f_max / df, 0)
                ),
            ));
        }
        if self.flat_shape != FlatShape::None {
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
        self.run_length().end_time_s(self.first_flat_time_s, rev, self.flat_length_m / self.speed_m_s)
    }

    /// A number of flat passages when `flat_passages` is set, else `duration_s`.
    pub fn run_length(&self) -> RunLength {
        match self.flat_passages {
            Some(n) => RunLength::Passages(n),
            None => RunLength::Duration(self.duration_s),
        }
    }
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
        assert_eq!(by("time_step_s").meaning(), "Δt (s).");
        assert_eq!(
            by("sleeper_offset_m").meaning(),
            "The position of sleeper 0, in [0, spacing): the sleepers are at offset + j·d, the wheel at x = 0 at t = 0 (m; discrete support)."
        );
        for p in Case::PARAMETERS {
            assert!(!p.meaning().is_empty(), "{}", p.name);
            assert_eq!(p.kind == ParameterKind::Choice, !p.choices.is_empty(), "{}", p.name);
            if let Value::String(s) = p.default_json() {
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
        ];
        assert_eq!(unitless, expected);
    }
}
