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
    /// A name that is not a parameter of MODEL.md.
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
        /// The parameter's name, as in MODEL.md.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// The per-step contact equation did not converge.
    #[error("the contact solve did not converge at t = {time_s} s after {iterations} iterations")]
    NotConverged {
        /// Simulated time of the failing step.
        time_s: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// A non-finite value or an unbounded response appeared during the run.
    #[error("the response diverged at t = {time_s} s: {what}")]
    Diverged {
        /// Simulated time where it was detected.
        time_s: f64,
        /// What was seen.
        what: String,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(field: &str, value: impl ToString, allowed: impl Into<String>) -> Error {
        Error::InvalidParameter { field: field.to_string(), value: value.to_string(), allowed: allowed.into() }
    }

    /// The parameter that the error is about, if it is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::UnknownParameter { name, .. } => Some(name),
            Error::InvalidParameter { field, .. } => Some(field),
            _ => None,
        }
    }

    /// True for errors caused by the input (as opposed to numerical failures of a valid case).
    pub fn is_input_error(&self) -> bool {
        matches!(self, Error::Json { .. } | Error::UnknownParameter { .. } | Error::InvalidParameter { .. })
    }
}

/// The core crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
