//! Fault injection, for tests only: `WHEELFLAT_FAULT` makes a run stop, fail a write or panic at
//! a chosen place, so that the tests of resumption, locking and failure are deterministic instead
//! of killing a process at a moment and hoping.
//!
//! The variable holds comma-separated `name=N` entries:
//!
//! - `abort-after-part=K`: once this run has saved its K-th checkpoint part, the process ends at
//!   once with exit code 137 (what a shell reports for SIGKILL), running no destructor and
//!   finishing no file: it leaves exactly what a kill at that moment leaves.
//! - `fail-write-after-part=K`: every checkpoint part after this run's K-th fails to be written,
//!   as on a full disk; the run ends with that I/O error (exit 1).
//! - `hold-after-part=K`: after its K-th part the run says `wheelflat: fault: holding after part
//!   K` on stderr and waits until its standard input is closed, then goes on: a run that is
//!   certainly still running, for the tests of the output's lock.
//! - `panic-at-point=N`: grid point N (a sweep's point, a limit study's combination) panics
//!   inside its computation.
//! - `panic-preparing-plan=K`: the K-th of the plans built ahead of the points (in parallel, before
//!   them) panics; the points that need it build it again, so the run goes on.
//!
//! Unset or empty, nothing happens. A malformed value is refused as bad input.

use std::sync::OnceLock;

/// The environment variable read.
pub const FAULT_VARIABLE: &str = "WHEELFLAT_FAULT";

/// The exit code of `abort-after-part`.
pub const ABORT_EXIT_CODE: i32 = 137;

/// The faults asked for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Fault {
    /// `abort-after-part=K`.
    pub abort_after_part: Option<usize>,
    /// `fail-write-after-part=K`.
    pub fail_write_after_part: Option<usize>,
    /// `hold-after-part=K`.
    pub hold_after_part: Option<usize>,
    /// `panic-at-point=N`.
    pub panic_at_point: Option<usize>,
    /// `panic-preparing-plan=K`.
    pub panic_preparing_plan: Option<usize>,
}

impl Fault {
    /// Parses a value of `WHEELFLAT_FAULT`; the error is the message for it.
    pub fn parse(text: &str) -> Result<Fault, String> {
        let mut fault = Fault::default();
        for entry in text.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let bad = || {
                format!(
                    "{FAULT_VARIABLE}={text}: `{entry}` is not a fault: expected abort-after-part=K, fail-write-after-part=K, hold-after-part=K, panic-at-point=N or panic-preparing-plan=K (whole numbers)"
                )
            };
            let (name, n) = entry.split_once('=').ok_or_else(bad)?;
            let n: usize = n.trim().parse().map_err(|_| bad())?;
            let slot = match name.trim() {
                "abort-after-part" => &mut fault.abort_after_part,
                "fail-write-after-part" => &mut fault.fail_write_after_part,
                "hold-after-part" => &mut fault.hold_after_part,
                "panic-at-point" => &mut fault.panic_at_point,
                "panic-preparing-plan" => &mut fault.panic_preparing_plan,
                _ => return Err(bad()),
            };
            *slot = Some(n);
        }
        Ok(fault)
    }

    /// The faults of this process's `WHEELFLAT_FAULT`, read once.
    pub fn from_env() -> Result<Fault, String> {
        static FAULT: OnceLock<Result<Fault, String>> = OnceLock::new();
        FAULT.get_or_init(|| Fault::parse(&std::env::var(FAULT_VARIABLE).unwrap_or_default())).clone()
    }

    /// Panics when `k` is the plan built ahead that was asked to panic.
    pub fn at_plan(&self, k: usize) {
        if self.panic_preparing_plan == Some(k) {
            panic!("{FAULT_VARIABLE}: injected panic preparing plan {k}");
        }
    }

    /// Panics when `index` is the point asked to panic.
    pub fn at_point(&self, index: usize) {
        if self.panic_at_point == Some(index) {
            panic!("{FAULT_VARIABLE}: injected panic at point {index}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_bad_ones_are_refused() {
        assert_eq!(Fault::parse(""), Ok(Fault::default()));
        let f = Fault::parse("abort-after-part=3, panic-at-point=17").unwrap();
        assert_eq!((f.abort_after_part, f.panic_at_point, f.fail_write_after_part), (Some(3), Some(17), None));
        assert_eq!(Fault::parse("fail-write-after-part=0").unwrap().fail_write_after_part, Some(0));
        for bad in ["abort", "abort-after-part=x", "kill=3", "panic-at-point=-1"] {
            let e = Fault::parse(bad).unwrap_err();
            assert!(e.starts_with(&format!("WHEELFLAT_FAULT={bad}:")) && e.contains("abort-after-part=K"), "{e}");
        }
    }
}
