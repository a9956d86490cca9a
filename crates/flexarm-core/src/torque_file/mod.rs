//! Torque schedules of `controller.kind = "external"`: the joint torques a caller
//! supplies, one pair per control period, held over the period (zero-order hold).
//! On the command line they come from a CSV file (`flexarm run SCENARIO --torques
//! FILE.csv`); the format is in `docs/scenario.md` ("Torque files"):
//!
//! ```text
//! # t (s), tau_1 (N m), tau_2 (N m)
//! t,tau_1,tau_2
//! 0,0.5,0
//! 0.25,0.5,-0.1
//! 1,0,0
//! ```
//!
//! - The header names the three columns `t`, `tau_1`, `tau_2`, each once, in any
//!   order; spaces around the names are ignored; other columns are refused.
//! - Blank lines and lines starting with `#` are skipped; LF or CRLF line endings, a
//!   final newline or none, and a UTF-8 byte order mark are accepted. Fields are
//!   separated by commas, without quoting.
//! - Each data row holds three finite numbers; the times increase strictly; there is
//!   at least one row.
//!
//! **Hold rule.** Row `k` holds its torques from `t_k` until the next row's time. The
//! controller samples the schedule at each control period start `s = t_start + j *
//! period` and holds that sample over the period, so a row that falls inside a
//! period takes effect at the next period start, and of several rows inside one
//! period only the last counts. A row counts as reached at `s` when `t_k <= s +
//! TIME_TOLERANCE * |s|` ([`TIME_TOLERANCE`]): a row written as `0.0015` is then
//! taken at the period start computed as `5.0 * 0.0003`, one ulp below it.
//!
//! Errors are [`TorqueFileError`]s that name the file, the 1-based line and the
//! 1-based character column (counted in characters from the line's start, pointing
//! at the offending field's first non-blank character), and say what would be
//! valid, e.g. ``torques.csv:4:7: column `tau_2`: must be a finite number, found
//! "abc"``.
//!
//! The module is independent of the controllers: it only reads, checks and samples
//! the schedule.
//!
//! The stages, one file each: the schedule and its sampling and writing
//! (`schedule.rs`: [`TorqueSchedule`]), the parser of three-column tables shared
//! with the angle histories of [`crate::angle_file`] (`table.rs`: [`parse_table`],
//! [`TableFormat`]), and this file's names and error type.

// `!(t > prev)` is meant: NaN must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::fmt;

mod schedule;
mod table;
#[cfg(test)]
mod tests;

pub use schedule::TorqueSchedule;
pub use table::{load_table, parse_table, Table, TableFormat, TORQUE_FORMAT};
pub(crate) use table::{read_table_text, row_location, short_code};

/// Relative tolerance on times: a row at `t_k` is in effect at `t` when `t_k <= t +
/// TIME_TOLERANCE * |t|`. One part in 1e9 covers the few ulps by which a decimal
/// time (`0.0015`) and the same time computed as `k as f64 * period` can differ,
/// and times summed row by row over millions of rows, while it stays below a
/// thousandth of the control period up to t = 1e6 periods.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// The column names of a torque file, in the order [`TorqueSchedule::to_csv`]
/// writes them: time (s), joint 1 torque (N m), joint 2 torque (N m).
pub const COLUMNS: [&str; 3] = ["t", "tau_1", "tau_2"];

/// Name put in [`TorqueFileError::file`] when a schedule was not read from a file
/// ([`TorqueSchedule::new`], [`TorqueSchedule::check_covers`]).
pub const NO_FILE: &str = "<schedule>";
/// A problem with a torque file or schedule: where it is and what would be valid.
///
/// Displayed as `FILE:LINE:COLUMN: MESSAGE`, the line and column left out when
/// unknown; the message starts with ``column `tau_2`: `` when one column is at fault.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueFileError {
    /// The file the schedule was read from, or [`NO_FILE`].
    pub file: String,
    /// 1-based line of the file; for [`TorqueSchedule::new`], the 1-based row.
    pub line: Option<usize>,
    /// 1-based character column of the offending field's first non-blank
    /// character (or where a missing field would start), if known.
    pub column: Option<usize>,
    /// What was found and what would be valid.
    pub message: String,
}

impl TorqueFileError {
    pub(crate) fn new(file: &str, line: Option<usize>, column: Option<usize>, message: impl Into<String>) -> Self {
        Self { file: file.to_string(), line, column, message: message.into() }
    }

    /// The same error naming `file`: for the errors of
    /// [`TorqueSchedule::check_covers`], which does not know where the schedule was
    /// read from.
    pub fn with_file(mut self, file: impl Into<String>) -> Self {
        self.file = file.into();
        self
    }
}

impl fmt::Display for TorqueFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for TorqueFileError {}
