//! The core crate's typed errors.

use thiserror::Error;

/// Everything that can go wrong in the core: bad input, or numerics that cannot be trusted.
///
/// Input errors always name the parameter, the value and what is allowed, so that the message
/// alone tells a user what to fix.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// The case text is not valid JSON.
    #[error("JSON syntax error at line {line}, column {column}: {message}")]
    Json {
        /// Line of the error, from 1.
        line: usize,
        /// Column of the error, from 1.
        column: usize,
        /// What the JSON parser said.
        message: String,
    },
    /// A key given twice in one JSON object. JSON parsers keep one of the two silently (serde_json
    /// the last), so a duplicate is refused rather than guessed at.
    #[error("duplicate key `{key}` at line {line}: each key may be given once in an object")]
    DuplicateKey {
        /// The key.
        key: String,
        /// The line of its second occurrence, from 1.
        line: usize,
    },
    /// A name that is not a parameter of docs/model.md.
    #[error("unknown parameter `{name}`{}", suggestion.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default())]
    UnknownParameter {
        /// The name as given.
        name: String,
        /// The closest known name, when one is close.
        suggestion: Option<String>,
    },
    /// A parameter with a value of the wrong type or outside its allowed range.
    #[error("parameter `{field}` = {value}: {allowed}")]
    InvalidParameter {
        /// The parameter's name, as in docs/model.md.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// A table that a case parameter names by file (`wheel_profile_file`, `rail_profile_file`, a
    /// `rail_roughness` band table) is missing, unreadable or wrong.
    #[error("parameter `{parameter}`: file `{file}`{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    File {
        /// The parameter that names the file.
        parameter: String,
        /// The file, as the case names it.
        file: String,
        /// The line at fault, from 1, when one is.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A speed plan used for a run it was not made for (another speed, time step, horizon,
    /// frequency grid or track than its [`crate::PlanKey`]): its kernels would give another run's
    /// physics without any sign of it.
    #[error("the speed plan was made for {field} = {plan}, but the run has {field} = {run}: make a plan for this run")]
    PlanMismatch {
        /// What differs: `speed_m_s`, `time_step_s`, `green_horizon_s`, `green_max_frequency_hz`,
        /// `green_frequency_step_hz`, `track` or `support`.
        field: String,
        /// The plan's value, as text.
        plan: String,
        /// The run's value, as text.
        run: String,
    },
    /// The per-step contact equation did not converge.
    #[error("the contact solve did not converge at t = {} s after {iterations} iterations", .time_s.shown())]
    NotConverged {
        /// Simulated time of the failing step.
        time_s: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// A non-finite value or an unbounded response appeared during the run.
    #[error("the response diverged at t = {} s: {what}", .time_s.shown())]
    Diverged {
        /// Simulated time where it was detected.
        time_s: f64,
        /// What was seen.
        what: String,
    },
}

/// A value as an error message shows it: numbers as JSON writes them (`1e308`, not 309 digits).
pub trait Shown {
    /// The value as text.
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        serde_json::Number::from_f64(*self).map(|n| n.to_string()).unwrap_or_else(|| self.to_string())
    }
}
/// `x` with `decimals` decimals, as `{:.N}` writes it, while that is short; past 10¹⁵ in size (where
/// `{:.N}` writes every digit), as [`Shown`] writes it.
pub fn shown_fixed(x: f64, decimals: usize) -> String {
    if x.abs() < 1e15 {
        format!("{x:.decimals$}")
    } else {
        x.shown()
    }
}

impl Shown for serde_json::Value {
    fn shown(&self) -> String {
        self.to_string()
    }
}
impl Shown for &serde_json::Value {
    fn shown(&self) -> String {
        self.to_string()
    }
}
impl Shown for &str {
    fn shown(&self) -> String {
        self.to_string()
    }
}
impl Shown for String {
    fn shown(&self) -> String {
        self.clone()
    }
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(field: &str, value: impl Shown, allowed: impl Into<String>) -> Error {
        Error::InvalidParameter { field: field.to_string(), value: value.shown(), allowed: allowed.into() }
    }

    /// The parameter that the error is about, if it is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::UnknownParameter { name, .. } => Some(name),
            Error::InvalidParameter { field, .. } => Some(field),
            Error::DuplicateKey { key, .. } => Some(key),
            Error::File { parameter, .. } => Some(parameter),
            _ => None,
        }
    }

    /// True for errors caused by the input (as opposed to numerical failures of a valid case).
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            Error::Json { .. }
                | Error::DuplicateKey { .. }
                | Error::UnknownParameter { .. }
                | Error::InvalidParameter { .. }
                | Error::File { .. }
        )
    }
}

/// The core crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
