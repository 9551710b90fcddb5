//! The public names of the outputs' columns, and a point's status.
//!
//! A status is written as text (the `status` column of `peaks.parquet` and `limits.parquet`):
//! `ok`, a limit search's `never exceeded` or `exceeded at from`, or the point's error message.
//! In the program it is the [`Status`] enum, so that no code compares strings.

/// The point index of a sweep's row (and of a checkpoint part's).
pub const POINT_COLUMN: &str = "point";
/// `ok`, or the error of that point (see [`Status`]).
pub const STATUS_COLUMN: &str = "status";
/// The `flat_passages` parameter as the case gave it (NaN when the run was set by `duration_s`):
/// the `flat_passages` column holds the summary's count of the passages covered.
pub const REQUESTED_PASSAGES_COLUMN: &str = "flat_passages_requested";
/// The highest value found with the field at or below the threshold (NaN for `exceeded at from`).
pub const LIMIT_VALUE_COLUMN: &str = "limit_value";
/// The lowest value found with the field above the threshold (NaN for `never exceeded`).
pub const EXCEEDED_VALUE_COLUMN: &str = "exceeded_value";
/// The runs a combination's search took.
pub const EVALUATIONS_COLUMN: &str = "evaluations";

/// The text of [`Status::Ok`].
pub const OK: &str = "ok";
/// The text of [`Status::NeverExceeded`].
pub const NEVER_EXCEEDED: &str = "never exceeded";
/// The text of [`Status::ExceededAtFrom`].
pub const EXCEEDED_AT_FROM: &str = "exceeded at from";

/// What became of one grid point or one limit search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// The point ran (or the search found its limit).
    Ok,
    /// A limit search whose field stays at or below the threshold up to `to`.
    NeverExceeded,
    /// A limit search whose field is already above the threshold at `from`.
    ExceededAtFrom,
    /// The point failed: its error (or its panic) as a message.
    Failed(String),
}

impl Status {
    /// The status as the `status` column writes it.
    pub fn as_str(&self) -> &str {
        match self {
            Status::Ok => OK,
            Status::NeverExceeded => NEVER_EXCEEDED,
            Status::ExceededAtFrom => EXCEEDED_AT_FROM,
            Status::Failed(message) => message,
        }
    }

    /// The status a `status` cell holds.
    pub fn parse(text: &str) -> Status {
        match text {
            OK => Status::Ok,
            NEVER_EXCEEDED => Status::NeverExceeded,
            EXCEEDED_AT_FROM => Status::ExceededAtFrom,
            other => Status::Failed(other.to_string()),
        }
    }

    /// True for [`Status::Ok`].
    pub fn is_ok(&self) -> bool {
        *self == Status::Ok
    }

    /// True for a point or search that failed (not a limit search's answer).
    pub fn is_failure(&self) -> bool {
        matches!(self, Status::Failed(_))
    }

    /// True when the row's value columns hold an answer: `ok`, `never exceeded` (the limit is
    /// `to`), `exceeded at from` (the limit is NaN, the exceeded value `from`).
    pub fn has_value(&self) -> bool {
        !self.is_failure()
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How many cells of a `status` column are failures.
pub fn failures(cells: &[String]) -> usize {
    cells.iter().filter(|s| Status::parse(s).is_failure()).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_round_trip_through_their_text() {
        for s in [Status::Ok, Status::NeverExceeded, Status::ExceededAtFrom, Status::Failed("speed_m_s: bad".into())] {
            assert_eq!(Status::parse(s.as_str()), s);
        }
        assert_eq!(Status::Ok.as_str(), "ok");
        assert_eq!(Status::NeverExceeded.as_str(), "never exceeded");
        assert_eq!(Status::ExceededAtFrom.as_str(), "exceeded at from");
        assert!(Status::parse("never exceeded").has_value() && !Status::parse("never exceeded").is_ok());
        assert!(Status::parse("the response diverged").is_failure());
        assert_eq!(failures(&["ok".into(), "x".into(), "exceeded at from".into(), "y".into()]), 2);
    }
}
